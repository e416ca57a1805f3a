<?xml version="1.0" encoding="utf-8"?>
<!-- SURFER-style clipping: the Clebsch diagonal cubic (preset "clebsch_cubic", a surface that runs off
     to infinity) clipped to a ball instead of a box, so every sheet ends in a round cut, as in the
     SURFER / surf galleries; two colours for the two sides (twosided BSDF), direct illumination.
       mitsuba-algebraic render scenes/surfer.xml -o surfer.exr
       mitsuba-algebraic render scenes/surfer.xml -o surfer_r1.exr -D radius=1.0
     The region of interest is the ball of clip_radius about clip_center (instead of bbox_min/bbox_max);
     the method defaults to the certified isolator (-D method=chebyshev/uniform for the paper's march). -->
<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="resx" value="320"/>
    <default name="resy" value="320"/>
    <default name="radius" value="1.3"/>
    <default name="method" value="isolate"/>
    <default name="max_depth" value="2"/>

    <integrator type="algebraic_path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="30"/>
        <transform name="to_world">
            <lookat origin="3.6, 2.6, 4.2" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$resx"/>
            <integer name="height" value="$resy"/>
        </film>
    </sensor>

    <shape type="algebraic" id="clebsch">
        <string name="surface" value="clebsch_cubic"/>
        <point name="clip_center" value="0, 0, 0"/>
        <float name="clip_radius" value="$radius"/>
        <string name="method" value="$method"/>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.85, 0.62, 0.18"/>
            </bsdf>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.2, 0.45, 0.8"/>
            </bsdf>
        </bsdf>
    </shape>

    <emitter type="directional">
        <vector name="direction" value="-0.45, -0.75, -0.5"/>
        <rgb name="irradiance" value="2.6, 2.5, 2.3"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.3, 0.3, 0.33"/>
    </emitter>
</scene>
