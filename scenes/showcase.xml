<?xml version="1.0" encoding="utf-8"?>
<!-- Showcase: algebraic shapes of degrees 3, 4 and 4 (Clebsch diagonal cubic, diffuse; ring torus,
     rough gold; the quartic "rounded cube" x^4 + y^4 + z^4 = 1, glass) next to native Mitsuba shapes
     (a sphere and a cube), all on one floor under an area light and a constant environment, casting
     shadows on each other. Path traced with algebraic_path.
     Render:  mitsuba-algebraic render scenes/showcase.xml -o showcase.exr -->
<scene version="3.0.0">
    <default name="spp" value="32"/>
    <default name="resx" value="400"/>
    <default name="resy" value="260"/>
    <default name="method" value="isolate"/>
    <default name="max_depth" value="8"/>

    <integrator type="algebraic_path">
        <integer name="max_depth" value="$max_depth"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0.6, 3.0, 6.4" target="0, 0.45, 0" up="0, 1, 0"/>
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

    <!-- Degree 4, closed: glass. Its normals point to f > 0 (outside), so refraction knows inside. -->
    <shape type="algebraic" id="rounded_cube">
        <string name="equation" value="x^4 + y^4 + z^4 - 1"/>
        <point name="bbox_min" value="-1.05, -1.05, -1.05"/>
        <point name="bbox_max" value="1.05, 1.05, 1.05"/>
        <string name="method" value="$method"/>
        <transform name="to_world">
            <rotate y="1" angle="30"/>
            <scale value="0.6"/>
            <translate x="0.05" y="0.6" z="0.2"/>
        </transform>
        <bsdf type="dielectric">
            <float name="int_ior" value="1.5"/>
        </bsdf>
    </shape>

    <!-- Degree 4: rough gold ring torus lying on the floor (preset axis z turned to y). -->
    <shape type="algebraic" id="torus">
        <string name="surface" value="torus"/>
        <string name="method" value="$method"/>
        <transform name="to_world">
            <rotate x="1" angle="-90"/>
            <scale value="0.75"/>
            <translate x="-1.85" y="0.3" z="0.35"/>
        </transform>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <float name="alpha" value="0.15"/>
        </bsdf>
    </shape>

    <!-- Degree 3: the Clebsch diagonal cubic, open (clipped to its box), two-sided diffuse. -->
    <shape type="algebraic" id="clebsch">
        <string name="surface" value="clebsch_cubic"/>
        <string name="method" value="$method"/>
        <transform name="to_world">
            <rotate y="1" angle="20"/>
            <scale value="0.55"/>
            <translate x="1.75" y="0.83" z="-0.5"/>
        </transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <rgb name="reflectance" value="0.2, 0.45, 0.75"/>
            </bsdf>
        </bsdf>
    </shape>

    <!-- Native Mitsuba shapes. -->
    <shape type="sphere" id="native_sphere">
        <point name="center" value="1.0, 0.4, 1.35"/>
        <float name="radius" value="0.4"/>
        <bsdf type="roughplastic">
            <rgb name="diffuse_reflectance" value="0.75, 0.15, 0.12"/>
            <float name="alpha" value="0.1"/>
        </bsdf>
    </shape>

    <shape type="cube" id="native_cube">
        <transform name="to_world">
            <scale value="0.35"/>
            <rotate y="1" angle="25"/>
            <translate x="-0.9" y="0.35" z="-1.3"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.7, 0.7, 0.65"/>
        </bsdf>
    </shape>

    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <scale value="12"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse">
            <rgb name="reflectance" value="0.5, 0.5, 0.5"/>
        </bsdf>
    </shape>

    <shape type="rectangle" id="light">
        <transform name="to_world">
            <scale value="1.2"/>
            <lookat origin="-2.5, 6, 3" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <emitter type="area">
            <rgb name="radiance" value="15, 14, 12"/>
        </emitter>
    </shape>

    <emitter type="constant">
        <rgb name="radiance" value="0.25, 0.3, 0.38"/>
    </emitter>
</scene>
