<!-- A 2 x 2 x 2 box of isotropic, non-absorbing fog (sigma_t 0.5) under a 1 x 1 area light 0.01 above its top face, direct lighting only (max_depth 2). benches/mitsuba/near_light.py renders it with Mitsuba and microscatter and checks rows of pixels against a quadrature of the single-scattering integral. -->
<scene version="3.0.0">
    <integrator type="volpath"><integer name="max_depth" value="2"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, -6" target="0, 0, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm"><integer name="width" value="64"/><integer name="height" value="64"/><rfilter type="box"/></film>
    </sensor>
    <medium type="homogeneous" id="fog">
        <rgb name="sigma_t" value="0.5, 0.5, 0.5"/>
        <rgb name="albedo" value="1, 1, 1"/>
        <phase type="isotropic"/>
    </medium>
    <bsdf type="null" id="boundary"/>
    <bsdf type="diffuse" id="black"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
    <shape type="cube">
        <ref id="boundary"/>
        <ref name="interior" id="fog"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale value="0.5, 0.5, 1"/><rotate x="1" angle="90"/><translate value="0, 1.01, 0"/></transform>
        <ref id="black"/>
        <emitter type="area"><rgb name="radiance" value="10, 10, 10"/></emitter>
    </shape>
</scene>
