// Procedural textures (GpuTexture): a blend factor f from (u, v) or from the 3D point,
// and the colour mix(diffuse, color, f). src/noise.rs `blend` is the CPU twin.

struct Texture {
    kind: u32,
    octaves: u32,
    fade: u32,
    seed: u32,
    color: vec3f,
    frequency: f32,
    repeat: vec2f,
    noise_frequency: f32,
    noise_amplitude: f32,
    world_from_render: vec3f,
    _pad: u32,
}

@group(1) @binding(7) var<storage, read> textures: array<Texture>;

// The lecture's brick wall: ten bricks per unit, every other row shifted by the parity
// test, mortar 0.1 wide.
fn brick_mortar(u: f32, v: f32) -> bool {
    let tx = floor(10.0 * u);
    let ty = floor(10.0 * v);
    let oddity = (i32(tx) & 1) == (i32(ty) & 1);
    return (oddity && 10.0 * u - tx < 0.1) || 10.0 * v - ty < 0.1;
}

fn texture_blend(t: Texture, uv: vec2f, p: vec3f) -> f32 {
    let uu = uv.x * t.repeat.x;
    let vv = uv.y * t.repeat.y;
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

//#if bumps
// Bumps (amplitude > 0) or dents (< 0): the shading normal tilted by the gradient of fBm
// noise at the world-space point (forward differences). Only shading changes; the
// geometric normal, the hit and the silhouette stay.
fn bumped(s: Surface) -> Surface {
    let m = materials[s.material];
    if m.bump == NONE {
        return s;
    }
    let b = textures[m.bump];
    let quintic = b.fade == 1u;
    let p = (s.p + b.world_from_render) * b.noise_frequency;
    let h = 1e-3;
    let f0 = noise_octaves(p, b.octaves, b.seed, quintic, false);
    let g = vec3f(
        noise_octaves(p + vec3f(h, 0.0, 0.0), b.octaves, b.seed, quintic, false) - f0,
        noise_octaves(p + vec3f(0.0, h, 0.0), b.octaves, b.seed, quintic, false) - f0,
        noise_octaves(p + vec3f(0.0, 0.0, h), b.octaves, b.seed, quintic, false) - f0,
    ) * (b.noise_frequency / h);
    let tangential = g - dot(g, s.ns) * s.ns;
    var out = s;
    let tilted = s.ns - b.noise_amplitude / b.noise_frequency * tangential;
    if dot(tilted, tilted) > 0.0 {
        out.ns = normalize(tilted);
    }
    return out;
}
//#endif

// The material with its texture applied: the pattern's colour becomes diffuse and ambient.
fn textured(m: Material, s: Surface) -> Material {
    var out = m;
    if m.texture != NONE {
        let t = textures[m.texture];
        let p = s.solid_point + select(vec3f(0.0), t.world_from_render, s.solid_in_render_space);
        let c = mix(m.diffuse, t.color, texture_blend(t, s.uv, p));
        out.diffuse = c;
        out.ambient = c;
    }
    return out;
}
