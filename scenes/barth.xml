<?xml version="1.0" encoding="utf-8"?>
<!-- The README's default scene: the Barth sextic (the paper's equation (1), preset "barth_sextic",
     clipped to its default box [-2, 2]^3) standing on a floor, lit by an area light and a sky-like
     constant environment, path traced with algebraic_path.
     Render:  mitsuba-algebraic render scenes/barth.xml -o barth.exr
     Every <default> can be overridden with -D name=value. The method (default: the certified
     isolator with adaptive segments) is one spec string, e.g. the paper's march:
     -D method=chebyshev/uniform, -D method=monomial/single, -D method=direct/step=0.002. -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="resx" value="320"/>
    <default name="resy" value="240"/>
    <default name="method" value="isolate"/>
    <default name="max_depth" value="6"/>

    <integrator type="algebraic_path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="38"/>
        <transform name="to_world">
            <lookat origin="6.5, 4.5, 8" target="0, -0.3, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$resx"/>
            <integer name="height" value="$resy"/>
            <rfilter type="gaussian"/>
        </film>
    </sensor>

    <shape type="algebraic" id="barth">
        <string name="surface" value="barth_sextic"/>
        <string name="method" value="$method"/>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.75, 0.42, 0.16"/>
            </bsdf>
        </bsdf>
    </shape>

    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="12"/>
            <rotate x="1" angle="-90"/>
            <translate y="-2"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.55, 0.55, 0.55"/>
        </bsdf>
    </shape>

    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale value="1.5"/>
            <rotate x="1" angle="90"/>
            <lookat origin="3, 8, 4" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="30, 28, 24"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.25, 0.3, 0.38"/>
    </emitter>
</scene>
