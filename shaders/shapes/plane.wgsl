// The plane y = 0 (unbounded, tested outside the BVH).

fn intersect_unit_plane(o: vec3f, d: vec3f, t_min: f32, t_max: f32) -> f32 {
    if d.y == 0.0 {
        return -1.0;
    }
    let t = -o.y / d.y;
    if t > t_min && t < t_max {
        return t;
    }
    return -1.0;
}
