// POV-Ray 3.7 twin of prism's scenes/depth_of_field.toml: same geometry, lights, camera,
// lens and resolution (512x320); materials as close as the two shading models allow (each
// renderer is compared only with its own converged reference, so they need not match).
// prism is right-handed, POV-Ray left-handed: z is negated.
// Parameters (Declare=NAME=VALUE), named as equal_error.py passes them: AN = focal-blur
// samples (blur_samples' maximum), ADAPT = k for the adaptive blur's variance 1/2^k.
#version 3.7;
#ifndef (AN)    #declare AN = 64;   #end
#ifndef (ADAPT) #declare ADAPT = 7; #end
global_settings { assumed_gamma 1.0 max_trace_level 5 ambient_light 1 }
background { rgb 0 }
// prism's fov_deg is vertical (35 deg); POV-Ray's angle is horizontal:
// 2 atan(tan 17.5 * 512/320) = 53.55 deg. prism's aperture is the lens radius (0.25);
// POV-Ray's aperture 1.0 gives the same blur (compared by eye side by side).
camera { perspective location <0, 1.2, -7> look_at <0, 0.8, 0>
         right x*512/320 up y angle 53.55
         aperture 1.0 focal_point <0, 0.8, 0>
         blur_samples 4, AN confidence 0.95 variance 1/pow(2, ADAPT) }
light_source { <4, 8, -6> color rgb 1 }
// prism's ambient light 0.15 times each material's ambient colour (its diffuse colour).
#declare A = 0.15;
plane { y, 0 pigment { rgb 0.75 } finish { ambient A diffuse 1 } }
sphere { <-1.6, 0.8, -3>, 0.8 pigment { rgb <0.85, 0.15, 0.1> }
         finish { ambient A diffuse 1 phong 0.5 phong_size 60 } }
sphere { <0, 0.8, 0>, 0.8 pigment { rgb <0.2, 0.75, 0.3> }
         finish { ambient A diffuse 1 phong 0.5 phong_size 60 } }
sphere { <1.8, 0.8, 4>, 0.8 pigment { rgb <0.15, 0.3, 0.9> }
         finish { ambient A diffuse 1 phong 0.5 phong_size 60 } }
