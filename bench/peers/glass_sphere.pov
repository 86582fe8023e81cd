// POV-Ray 3.7 twin of prism's scenes/glass_sphere.toml: same geometry, light, camera and
// resolution (512x320); materials as close as the two shading models allow (each renderer
// is compared only with its own converged reference). z is negated (POV-Ray is
// left-handed). One point light: the only noise is the pixel sampling (anti-aliasing).
#version 3.7;
global_settings { assumed_gamma 1.0 max_trace_level 7 adc_bailout 0.0001 ambient_light 1 }
background { rgb <0.55, 0.7, 0.9> }
// prism's fov_deg 40 is vertical; POV-Ray's angle is horizontal: 2 atan(tan 20 * 1.6).
camera { perspective location <0, 1.6, -6.5> look_at <0, 0.9, 0>
         right x*512/320 up y angle 60.43 }
light_source { <3, 6, -4> color rgb 1 }
#declare A = 0.15;
plane { y, 0 pigment { rgb 0.8 } finish { ambient A diffuse 1 } }
// ior 1.5 with exact Fresnel, transmission (0.95, 0.97, 0.95), specular 0.9 / shininess 300.
sphere { <0, 1, 0>, 1
  material {
    texture { pigment { rgbf <0.95, 0.97, 0.95, 1> }
              finish { ambient 0 diffuse 0 phong 0.9 phong_size 300
                       reflection { 0, 1 fresnel on } conserve_energy } }
    interior { ior 1.5 }
  }
}
#declare Red = finish { ambient A diffuse 1 };
box { -1, 1 scale 0.6 translate <-1.6, 0.6, 2.5> pigment { rgb <0.85, 0.15, 0.1> } finish { Red } }
box { -1, 1 scale <0.5, 0.9, 0.3> translate <0, 0.9, 3> pigment { rgb <0.9, 0.8, 0.15> } finish { Red } }
box { -1, 1 scale 0.6 translate <1.6, 0.6, 2.5> pigment { rgb <0.15, 0.3, 0.85> } finish { Red } }
