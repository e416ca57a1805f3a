<?xml version="1.0" encoding="utf-8"?>
<!-- The paper's Figure 2 view: a close-up of the Barth sextic on its thin parts, where cones meet at the nodes (preset "barth_sextic", box [-2, 2]^3) under
     direct illumination, for re-rendering the same view with different methods, e.g.
       mitsuba-algebraic render scenes/figure2.xml -o direct.exr   -D method=direct
       mitsuba-algebraic render scenes/figure2.xml -o mono.exr     -D method=monomial/single
       mitsuba-algebraic render scenes/figure2.xml -o cheb.exr     -D method=chebyshev/uniform/step=0.01
     (-D method takes a spec HEAD[/SEGMENTS][/KEY=VALUE...], see the README; default: isolate.)
     (Figure 2: single segments in each basis show noise around the thin parts; 2e direct; 2f uniform segments.) Low-noise lighting:
     a directional key light (no sampling noise) plus a dim constant ambient; max_depth 2. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="resx" value="400"/>
    <default name="resy" value="400"/>
    <default name="method" value="isolate"/>
    <default name="max_depth" value="2"/>
    <default name="tgt_x" value="0"/>
    <default name="tgt_y" value="0"/>
    <default name="tgt_z" value="0"/>
    <default name="cam_x" value="3.1"/>
    <default name="cam_y" value="2.0"/>
    <default name="cam_z" value="4.5"/>

    <integrator type="algebraic_path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="$cam_x, $cam_y, $cam_z" target="$tgt_x, $tgt_y, $tgt_z" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$resx"/>
            <integer name="height" value="$resy"/>
        </film>
    </sensor>

    <shape type="algebraic" id="barth">
        <string name="surface" value="barth_sextic"/>
        <string name="method" value="$method"/>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.8, 0.5, 0.2"/>
            </bsdf>
        </bsdf>
    </shape>

    <emitter type="directional">
        <vector name="direction" value="-0.45, -0.75, -0.5"/>
        <rgb name="irradiance" value="2.6, 2.5, 2.3"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.22, 0.24, 0.28"/>
    </emitter>
</scene>
