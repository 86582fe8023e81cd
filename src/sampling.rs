//! Host-side sample patterns: stratum layouts and Poisson-disk tables the shader reads.

/// Splits `n` strata into an `nx × ny` grid with `nx · ny = n`, as square as `n` allows
/// (nx is the largest divisor of n not above √n; a prime n gives 1 × n).
pub fn strata(n: u32) -> (u32, u32) {
    let n = n.max(1);
    let mut nx = (n as f64).sqrt().floor() as u32;
    while !n.is_multiple_of(nx) {
        nx -= 1;
    }
    (nx, n / nx)
}

/// Distance between two points of the unit torus (the pattern tiles the pixel grid).
pub fn toroidal_distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    let d = |x: f32, y: f32| {
        let d = (x - y).abs();
        d.min(1.0 - d)
    };
    d(a[0], b[0]).hypot(d(a[1], b[1]))
}

/// SplitMix64, for deterministic host-side patterns.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e3779b97f4a7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` points in the unit torus, no two closer than the returned distance ε, by Bridson's
/// algorithm ("Fast Poisson Disk Sampling in Arbitrary Dimensions", SIGGRAPH sketches 2007;
/// k = 30 candidates in the annulus [ε, 2ε]). ε starts near the densest packing for `n`
/// points and shrinks until a run yields at least `n`; a random subset of `n` is kept,
/// which keeps the minimum distance.
pub fn poisson_disk(n: u32, seed: u64) -> (Vec<[f32; 2]>, f32) {
    let n = n.max(1) as usize;
    if n == 1 {
        return (vec![[0.5, 0.5]], 1.0);
    }
    let mut rng = SplitMix(seed ^ 0x005e_ed0f_d15c);
    // Maximal Poisson-disk sets reach a density of about 0.7 of hexagonal packing.
    let mut radius = (2.0 / (3f64.sqrt() * n as f64)).sqrt() * 0.9;
    loop {
        let points = bridson(radius, &mut rng);
        if points.len() >= n {
            let mut points = points;
            // Fisher–Yates prefix: a uniform random subset of size n.
            for i in 0..n {
                let j = i
                    + ((rng.next() * (points.len() - i) as f64) as usize).min(points.len() - i - 1);
                points.swap(i, j);
            }
            points.truncate(n);
            let table = points.iter().map(|p| [p[0] as f32, p[1] as f32]).collect();
            return (table, radius as f32 * (1.0 - 1e-6));
        }
        radius *= 0.95;
    }
}

fn bridson(radius: f64, rng: &mut SplitMix) -> Vec<[f64; 2]> {
    let cell = radius / 2f64.sqrt();
    let side = (1.0 / cell).ceil() as usize;
    let cell = 1.0 / side as f64;
    let mut grid: Vec<Option<usize>> = vec![None; side * side];
    let cell_of = |p: [f64; 2]| ((p[0] / cell) as usize % side, (p[1] / cell) as usize % side);
    let far_enough = |p: [f64; 2], points: &[[f64; 2]], grid: &[Option<usize>]| {
        let (cx, cy) = cell_of(p);
        let reach = 2;
        for dy in -reach..=reach {
            for dx in -reach..=reach {
                let x = (cx as i64 + dx).rem_euclid(side as i64) as usize;
                let y = (cy as i64 + dy).rem_euclid(side as i64) as usize;
                if let Some(i) = grid[y * side + x] {
                    let q = points[i];
                    let d = |a: f64, b: f64| {
                        let d = (a - b).abs();
                        d.min(1.0 - d)
                    };
                    if d(p[0], q[0]).hypot(d(p[1], q[1])) < radius {
                        return false;
                    }
                }
            }
        }
        true
    };
    let first = [rng.next(), rng.next()];
    let mut points = vec![first];
    let (fx, fy) = cell_of(first);
    grid[fy * side + fx] = Some(0);
    let mut active = vec![0usize];
    while !active.is_empty() {
        let a = (rng.next() * active.len() as f64) as usize % active.len();
        let base = points[active[a]];
        let mut placed = false;
        for _ in 0..30 {
            let r = radius * (1.0 + rng.next());
            let phi = std::f64::consts::TAU * rng.next();
            let p = [
                (base[0] + r * phi.cos()).rem_euclid(1.0),
                (base[1] + r * phi.sin()).rem_euclid(1.0),
            ];
            if far_enough(p, &points, &grid) {
                let (x, y) = cell_of(p);
                grid[y * side + x] = Some(points.len());
                active.push(points.len());
                points.push(p);
                placed = true;
                break;
            }
        }
        if !placed {
            active.swap_remove(a);
        }
    }
    points
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strata_multiply_to_n_and_are_near_square() {
        for n in 1..200 {
            let (x, y) = strata(n);
            assert_eq!(x * y, n);
            assert!(x <= y);
        }
        assert_eq!(strata(16), (4, 4));
        assert_eq!(strata(20), (4, 5));
    }

    #[test]
    fn poisson_tables_keep_their_minimum_distance() {
        for n in [2, 4, 16, 20, 64, 256] {
            let (pts, eps) = poisson_disk(n, 1);
            assert_eq!(pts.len(), n as usize);
            // ε must be a real spacing, not a degenerate one: at least half of the
            // hexagonal-packing distance for n points.
            let hex = (2.0 / (3f32.sqrt() * n as f32)).sqrt();
            assert!(eps >= 0.5 * hex, "n={n}: ε {eps} vs hex {hex}");
            for i in 0..pts.len() {
                assert!(pts[i].iter().all(|c| (0.0..1.0).contains(c)));
                for j in 0..i {
                    assert!(
                        toroidal_distance(pts[i], pts[j]) >= eps,
                        "n={n}: points {i},{j} too close"
                    );
                }
            }
        }
    }
}
