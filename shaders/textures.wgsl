// Textures (GpuTexture). Procedural ones give a blend factor f from (u, v) or from the 3D
// point, and the colour mix(base, color, f) (src/noise.rs `blend` is the CPU twin); image
// ones are read from the texel buffer with nearest, bilinear or trilinear filtering, the
// mip level chosen from the ray cone's footprint.

struct Texture {
    kind: u32,
    octaves: u32,
    fade: u32,
    seed: u32,
    color: vec3f,
    frequency: f32,
    uv_u: vec3f,
    noise_frequency: f32,
    uv_v: vec3f,
    noise_amplitude: f32,
    world_from_render: vec3f,
    image_filter: u32,
    image_size: vec2u,
    image_levels: u32,
    image_offset: u32,
    image_srgb: u32,
    strength: f32,
    _pad: vec2u,
}

@group(SCENE_GROUP) @binding(TEXTURES_BINDING) var texture_records: texture_2d<u32>;

// Texture `i`: seven texels, its words in GpuTexture's order.
fn texture_record(i: u32) -> Texture {
    let a = record_texel(texture_records, 7u * i);
    let b = record_texel(texture_records, 7u * i + 1u);
    let c = record_texel(texture_records, 7u * i + 2u);
    let d = record_texel(texture_records, 7u * i + 3u);
    let e = record_texel(texture_records, 7u * i + 4u);
    let f = record_texel(texture_records, 7u * i + 5u);
    let g = record_texel(texture_records, 7u * i + 6u);
    return Texture(
        a.x, a.y, a.z, a.w,
        bitcast<vec3f>(b.xyz), bitcast<f32>(b.w),
        bitcast<vec3f>(c.xyz), bitcast<f32>(c.w),
        bitcast<vec3f>(d.xyz), bitcast<f32>(d.w),
        bitcast<vec3f>(e.xyz), e.w,
        f.xy, f.z, f.w,
        g.x, bitcast<f32>(g.y), g.zw,
    );
}

// The texture's own (u, v): repeat, rotation and offset applied.
fn texture_uv(t: Texture, uv: vec2f) -> vec2f {
    let h = vec3f(uv, 1.0);
    return vec2f(dot(t.uv_u, h), dot(t.uv_v, h));
}

// The linear part of that map, as a matrix acting on uv differences.
fn texture_uv_linear(t: Texture) -> mat2x2f {
    return mat2x2f(vec2f(t.uv_u.x, t.uv_v.x), vec2f(t.uv_u.y, t.uv_v.y));
}

//#if image_textures
// Every image's mip chain, RGBA8 per u32, red in the low byte.
@group(SCENE_GROUP) @binding(TEXELS_BINDING) var texel_records: texture_2d<u32>;

fn srgb_to_linear(c: vec3f) -> vec3f {
    return select(pow((c + 0.055) / 1.055, vec3f(2.4)), c / 12.92, c <= vec3f(0.04045));
}

fn level_size(t: Texture, level: u32) -> vec2u {
    return max(t.image_size >> vec2u(level), vec2u(1u));
}

// One texel of a level, wrapped (images repeat), decoded to linear values.
fn image_texel(t: Texture, level: u32, offset: u32, xy: vec2i) -> vec4f {
    let size = vec2i(level_size(t, level));
    let w = ((xy % size) + size) % size;
    let c = unpack4x8unorm(record_word(texel_records, offset + u32(w.y * size.x + w.x)));
    if t.image_srgb != 0u {
        return vec4f(srgb_to_linear(c.rgb), c.a);
    }
    return c;
}

fn level_offset(t: Texture, level: u32) -> u32 {
    var offset = t.image_offset;
    for (var l = 0u; l < level; l++) {
        let s = level_size(t, l);
        offset += s.x * s.y;
    }
    return offset;
}

// The four texels around uv, weighted by distance (texel centres at half-integers).
fn image_bilinear(t: Texture, level: u32, uv: vec2f) -> vec4f {
    let offset = level_offset(t, level);
    let p = fract(uv) * vec2f(level_size(t, level)) - 0.5;
    let i = vec2i(floor(p));
    let f = p - floor(p);
    let a = mix(image_texel(t, level, offset, i), image_texel(t, level, offset, i + vec2i(1, 0)), f.x);
    let b = mix(image_texel(t, level, offset, i + vec2i(0, 1)), image_texel(t, level, offset, i + vec2i(1, 1)), f.x);
    return mix(a, b, f.y);
}

// The image at the texture's (u, v); `duv` holds how (u, v) changes across the footprint
// (two axes), from which trilinear filtering picks lambda = log2(footprint in texels).
fn image_sample(t: Texture, uv: vec2f, duv: mat2x2f) -> vec4f {
    if t.image_filter == IMAGE_FILTER_NEAREST {
        let xy = vec2i(floor(fract(uv) * vec2f(t.image_size)));
        return image_texel(t, 0u, t.image_offset, xy);
    }
    if t.image_filter == IMAGE_FILTER_BILINEAR {
        return image_bilinear(t, 0u, uv);
    }
    let size = vec2f(t.image_size);
    let texels_across = max(length(duv[0] * size), length(duv[1] * size));
    let top = f32(t.image_levels - 1u);
    // NaN-safe: a degenerate footprint (NaN or infinite) gives the coarsest level.
    var lambda = top;
    if texels_across < 1e30 {
        lambda = clamp(log2(max(texels_across, 1e-8)), 0.0, top);
    }
    let l0 = u32(floor(lambda));
    let fine = image_bilinear(t, l0, uv);
    if l0 + 1u > u32(top) {
        return fine;
    }
    return mix(fine, image_bilinear(t, l0 + 1u, uv), lambda - f32(l0));
}

// The image texture t at surface s: its (u, v) and footprint mapped by the uv transform.
fn image_at(t: Texture, s: Surface) -> vec4f {
    return image_sample(t, texture_uv(t, s.uv), texture_uv_linear(t) * s.duv);
}

// How (u, v) changes across a ray cone of width `width` arriving along d: the ellipse the
// cone cuts from the tangent plane has half-axes `width` across d and width/|cos theta|
// along it; each axis a maps to uv by least squares through [dp/du dp/dv]
// (duv = G^-1 J^T a with G = J^T J), after Akenine-Moller et al., "Improved Shader and
// Texture Level of Detail Using Ray Cones", JCGT 10(1), 2021. Singular maps (the sphere's
// poles) give an infinite footprint: the coarsest level.
fn uv_footprint(s: Surface, d: vec3f, width: f32) -> mat2x2f {
    let n = s.ng;
    let cos_theta = max(abs(dot(d, n)), 1e-4);
    var across = cross(d, n);
    if dot(across, across) < 1e-12 {
        across = select(cross(n, vec3f(1.0, 0.0, 0.0)), cross(n, vec3f(0.0, 1.0, 0.0)), abs(n.x) > 0.5);
    }
    across = normalize(across);
    let along = cross(n, across);
    let a1 = across * width;
    let a2 = along * (width / cos_theta);
    let g00 = dot(s.dp_du, s.dp_du);
    let g01 = dot(s.dp_du, s.dp_dv);
    let g11 = dot(s.dp_dv, s.dp_dv);
    let det = g00 * g11 - g01 * g01;
    if !(det > 1e-30 * max(g00 * g11, 1e-30)) {
        return mat2x2f(vec2f(F32_MAX), vec2f(F32_MAX));
    }
    let inv = mat2x2f(vec2f(g11, -g01), vec2f(-g01, g00)) * (1.0 / det);
    let j1 = vec2f(dot(s.dp_du, a1), dot(s.dp_dv, a1));
    let j2 = vec2f(dot(s.dp_du, a2), dot(s.dp_dv, a2));
    return mat2x2f(inv * j1, inv * j2);
}
//#endif

// The lecture's brick wall: ten bricks per unit, every other row shifted by the parity
// test, mortar 0.1 wide.
fn brick_mortar(u: f32, v: f32) -> bool {
    let tx = floor(10.0 * u);
    let ty = floor(10.0 * v);
    let oddity = (i32(tx) & 1) == (i32(ty) & 1);
    return (oddity && 10.0 * u - tx < 0.1) || 10.0 * v - ty < 0.1;
}

fn texture_blend(t: Texture, uv: vec2f, p: vec3f) -> f32 {
    let tuv = texture_uv(t, uv);
    let uu = tuv.x;
    let vv = tuv.y;
    if t.kind == TEXTURE_CHECKER {
        return select(0.0, 1.0, abs((floor(uu) + floor(vv)) % 2.0) > 0.5);
    }
    if t.kind == TEXTURE_STRIPES {
        return select(0.0, 1.0, abs(floor(uu) % 2.0) > 0.5);
    }
    if t.kind == TEXTURE_BRICK {
        return select(0.0, 1.0, brick_mortar(uu, vv));
    }
//#if noise
    let quintic = t.fade == 1u;
    let tau = 6.2831853;
    if t.kind == TEXTURE_WOOD {
        let q = p * t.frequency;
        let n = noise3(p * t.noise_frequency, t.seed, quintic);
        let w = q.x * q.x + q.z * q.z + t.noise_amplitude * n;
        return w - floor(w);
    }
    let absolute = t.kind == TEXTURE_MARBLE;
    let n = noise_octaves(p * t.noise_frequency, t.octaves, t.seed, quintic, absolute);
    return 0.5 + 0.5 * sin(tau * t.frequency * p.x + t.noise_amplitude * n);
//#else
    return 0.0;
//#endif
}

//#if bumps || normal_maps
// Bumps (amplitude > 0) or dents (< 0): the shading normal tilted by the gradient of fBm
// noise at the world-space point (forward differences); or a tangent-space normal map.
// Only shading changes; the geometric normal, the hit and the silhouette stay.
fn bumped(s: Surface) -> Surface {
    let m = material_record(s.material);
    if m.bump == NONE {
        return s;
    }
    let b = texture_record(m.bump);
//#if normal_maps
    if b.kind == TEXTURE_IMAGE {
        return normal_mapped(s, b);
    }
//#endif
//#if bumps
    let quintic = b.fade == 1u;
    let p = (s.p + b.world_from_render) * b.noise_frequency;
    let h = 1e-3;
    // The noise at p and a step h along each axis, in a loop so the driver compiles one
    // copy of the noise, not four (cold setup of scenes/bumps.toml 4.3-5.1 s -> 2.9-3.9 s).
    var f = vec4f(0.0);
    for (var k = 0u; k < 4u; k++) {
        let step = select(vec3f(0.0), vec3f(h) * vec3f(vec3u(k) == vec3u(1u, 2u, 3u)), k > 0u);
        f[k] = noise_octaves(p + step, b.octaves, b.seed, quintic, false);
    }
    let g = (f.yzw - f.x) * (b.noise_frequency / h);
    let tangential = g - dot(g, s.ns) * s.ns;
    var out = s;
    let tilted = s.ns - b.noise_amplitude / b.noise_frequency * tangential;
    if dot(tilted, tilted) > 0.0 {
        out.ns = normalize(tilted);
    }
    return out;
//#else
    return s;
//#endif
}
//#endif

//#if normal_maps
// The texel (r, g, b) -> 2 (r, g, b) - 1 is the normal in the frame (T, B, n): T along
// dp/du' and B along -dp/dv' (image up, since v grows down an image; the convention of
// "OpenGL" normal maps), both of the texture's transformed (u', v'), made orthonormal
// about the shading normal. `strength` scales the tilt.
fn normal_mapped(s: Surface, b: Texture) -> Surface {
    let c = image_at(b, s).xyz * 2.0 - 1.0;
    let m = texture_uv_linear(b);
    let det = determinant(m);
    if det == 0.0 {
        return s;
    }
    // Columns of J M^-1: the point's derivatives along the transformed coordinates.
    let mi = mat2x2f(vec2f(m[1].y, -m[0].y), vec2f(-m[1].x, m[0].x)) * (1.0 / det);
    let du = s.dp_du * mi[0].x + s.dp_dv * mi[0].y;
    let dv = s.dp_du * mi[1].x + s.dp_dv * mi[1].y;
    let n = s.ns;
    var t = du - dot(du, n) * n;
    if dot(t, t) < 1e-20 {
        t = dv - dot(dv, n) * n;
        t = cross(n, t);
    }
    if dot(t, t) < 1e-20 {
        return s;
    }
    t = normalize(t);
    var bt = cross(n, t);
    if dot(bt, -dv) < 0.0 {
        bt = -bt;
    }
    var out = s;
    let tilted = b.strength * (c.x * t + c.y * bt) + max(c.z, 0.0) * n;
    if dot(tilted, tilted) > 0.0 {
        out.ns = normalize(tilted);
    }
    return out;
}
//#endif

// Texture t's colour at s over `base`: the texel for images, the pattern's blend otherwise.
fn texture_colour(t: Texture, s: Surface, base: vec3f) -> vec3f {
//#if image_textures
    if t.kind == TEXTURE_IMAGE {
        // The texel, tinted by the texture's colour (1 unless set; glTF's base colour factor).
        return image_at(t, s).rgb * t.color;
    }
//#endif
    let p = s.solid_point + select(vec3f(0.0), t.world_from_render, s.solid_in_render_space);
    return mix(base, t.color, texture_blend(t, s.uv, p));
}

// The material with its textures applied: the diffuse texture's colour becomes diffuse and
// ambient, the specular map's the specular colour. Both maps go through one texture_colour
// call, in a loop: each call site inlines the whole texture code, which is most of what
// the driver compiles for a textured scene.
fn textured(m: Material, s: Surface) -> Material {
    var out = m;
    for (var k = 0u; k < 2u; k++) {
        let diffuse = k == 0u;
        let map = select(m.specular_map, m.texture, diffuse);
        if map == NONE {
            continue;
        }
        let c = texture_colour(texture_record(map), s, select(m.specular, m.diffuse, diffuse));
        if diffuse {
            out.diffuse = c;
            out.ambient = c;
        } else {
            out.specular = c;
        }
    }
    return out;
}
