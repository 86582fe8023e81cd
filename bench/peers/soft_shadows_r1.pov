// POV-Ray 3.7 twin of prism's scenes/soft_shadows_r1.toml: same geometry, light, camera and
// resolution (512x384); materials as close as the two shading models allow (each renderer
// is compared only with its own converged reference, so they need not match exactly).
// prism is right-handed, POV-Ray left-handed: z is negated, and so is the box's rotation.
// Parameters (Declare=NAME=VALUE): AN = area-light samples per axis (AN x AN; <= 1 gives a
// point light), ADAPT = adaptive level (-1 = full array), JIT = 1 for jittered samples.
#version 3.7;
#ifndef (AN)    #declare AN = 8;     #end
#ifndef (ADAPT) #declare ADAPT = -1; #end
#ifndef (JIT)   #declare JIT = 1;    #end
global_settings { assumed_gamma 1.0 max_trace_level 5 ambient_light 1 }
background { rgb 0 }
// prism's fov_deg is vertical (40 deg); POV-Ray's angle is horizontal: 2 atan(tan 20 * 4/3).
camera { perspective location <0, 5, -10> look_at <0, 0.8, 0>
         right x*512/384 up y angle 51.78 }
// prism: sphere light, radius 1, 20 shadow rays, intensity 1, no fall-off.
light_source { <8, 18, -4> color rgb 1
  #if (AN > 1)
    area_light <2, 0, 0>, <0, 2, 0>, AN, AN circular orient
    #if (JIT) jitter #end
    #if (ADAPT >= 0) adaptive ADAPT #end
  #end
}
// prism's ambient light 0.1 times each material's ambient colour (its diffuse colour).
#declare A = 0.1;
plane { y, 0 pigment { rgb 0.8 } finish { ambient A diffuse 1 } }
sphere { <-1.2, 1, 0>, 1 pigment { rgb <0.8, 0.2, 0.15> }
         finish { ambient A diffuse 1 phong 0.4 phong_size 40 } }
box { -1, 1 scale 0.75 rotate <0, -25, 0> translate <1.5, 0.75, 0.5>
      pigment { rgb <0.2, 0.35, 0.8> } finish { ambient A diffuse 1 } }
