// The error estimate between passes, on the GPU so a render need not read its image back
// to decide whether to go on: per pixel the estimated variance of its mean, summed per
// workgroup for the image's RMSE; with the adaptive sampler also the list of pixels that
// still need samples. Dispatched over the render's region (`dispatch.tile_*`).

// Per workgroup: (sum over its pixels of the mean over channels of the variance of the
// pixel mean, pixels with an estimate).
@group(FRAME_GROUP) @binding(ERROR_PARTIALS_BINDING) var<storage, read_write> error_partials: array<vec2f>;
//#if sampler_adaptive
@group(FRAME_GROUP) @binding(ACTIVE_COUNT_BINDING) var<storage, read_write> active_count: atomic<u32>;
// The 8×8 tiles an adaptive estimate revisits. Only the pixels of the active list take
// samples in a round, and a pixel's decision reads pixels at most RATIO_RADIUS + 1 = 3
// away, so a tile whose 3×3 tiles around it held no active pixel keeps its decision and
// its error partial: the next estimate visits only the tiles next to active ones, and its
// cost follows the pixels still going on, not the image. Two lists, written by alternate
// rounds: counts at 0 and 1, list r%2 from 2 + (r%2)·capacity.
@group(FRAME_GROUP) @binding(ESTIMATE_TILES_BINDING) var<storage, read_write> estimate_tiles: array<atomic<u32>>;
// Per tile, the last round that put it on a list (so it goes on once per round).
@group(FRAME_GROUP) @binding(TILE_MARKS_BINDING) var<storage, read_write> tile_marks: array<atomic<u32>>;
//#endif

var<workgroup> workgroup_error: array<vec2f, 64>;

// The variance of pixel `index`'s mean, averaged over its channels; negative when its
// samples cannot tell. With the sequence samplers it comes from the two replicates'
// means A and B: E[(A − B)²] = v_A + v_B, and the pixel mean (n_A·A + n_B·B)/n has variance
// (n_A²·v_A + n_B²·v_B)/n², so with v_A ≈ v_B the estimate is (A − B)²/2 · (n_A² + n_B²)/n².
// With the other samplers it is s²/n, s² the unbiased sample variance (exact for
// independent samples, an upper bound for stratified ones).
fn pixel_error2(index: u32) -> f32 {
    let sum = accum_sum[index];
    if uses_sequence() {
        return replicate_error2(sum, accum_odd[index]);
    }
    return iid_error2(sum, accum_sq[index]);
}

// The replicates' estimate above from a pixel's sums and its odd samples' sums.
fn replicate_error2(sum: vec4f, odd: vec4f) -> f32 {
    let n = sum.w;
    let n_b = odd.w;
    let n_a = n - n_b;
    if n_a < 1.0 || n_b < 1.0 {
        return -1.0;
    }
    let d = (sum.xyz - odd.xyz) / n_a - odd.xyz / n_b;
    let scale = 0.5 * (n_a * n_a + n_b * n_b) / (n * n);
    return dot(d * d, vec3f(scale / 3.0));
}

// The independent-sample variance s²/n of a pixel's mean (averaged over channels) from its
// sums and sums of squares: an upper bound for stratified samples, but with n − 1 degrees
// of freedom instead of the replicates' one. Negative when unknown.
fn iid_error2(sum: vec4f, sq: vec4f) -> f32 {
    let n = sum.w;
    if n < 2.0 {
        return -1.0;
    }
    let variance = max(sq.xyz - sum.xyz * sum.xyz / n, vec3f(0.0)) / (n - 1.0);
    return dot(variance, vec3f(1.0 / 3.0)) / n;
}

fn in_region(p: vec2i) -> bool {
    let lo = vec2i(dispatch.tile_origin);
    return all(p >= lo) && all(p < lo + vec2i(dispatch.tile_size));
}

//#if sampler_adaptive
// Which of the workgroup's pixels go on, and where its run of the list starts.
var<workgroup> workgroup_active: array<u32, 64>;
var<workgroup> workgroup_base: u32;

// The adaptive decision needs each pixel's error with little noise of its own: a stop
// decided on the replicates' one degree of freedom picks the pixels whose two replicates
// agree by chance, and the image's estimate then reads low. So a pixel's decision error is
// its own s²/n (many degrees of freedom, and edges keep their high value) scaled by how
// much lower the replicates' estimate is than s²/n over the (2·RATIO_RADIUS + 1)² window
// around it (what stratification gains there, which varies slowly).
const RATIO_RADIUS: u32 = 2u;
const TILE_ERROR_SIDE: u32 = 10u + 2u * RATIO_RADIUS;

// The workgroup's 8×8 pixels with a margin of RATIO_RADIUS + 1: (replicate, s²/n) errors,
// negative where unknown or outside the region; then the decision errors of the inner
// 10×10. Each pixel's figures are computed once, not once per window that reads them.
var<workgroup> tile_error: array<vec2f, TILE_ERROR_SIDE * TILE_ERROR_SIDE>;
var<workgroup> tile_decision: array<f32, 100>;

fn load_tile_error(group_origin: vec2i, local: u32) {
    let margin = i32(RATIO_RADIUS) + 1;
    for (var k = local; k < TILE_ERROR_SIDE * TILE_ERROR_SIDE; k += 64u) {
        let q = group_origin + vec2i(i32(k % TILE_ERROR_SIDE) - margin, i32(k / TILE_ERROR_SIDE) - margin);
        var e = vec2f(-1.0);
        if in_region(q) {
            // Each of the pixel's sums read once for both figures (on a CPU driver every
            // storage read is a loop over the lanes). The adaptive sampler is a sequence
            // sampler, so it has replicates.
            let index = film_index(vec2u(q));
            let sum = accum_sum[index];
            e = vec2f(replicate_error2(sum, accum_odd[index]), iid_error2(sum, accum_sq[index]));
        }
        tile_error[k] = e;
    }
}

fn decide_tile_error(group_origin: vec2i, local: u32) {
    for (var k = local; k < 100u; k += 64u) {
        let cx = k % 10u + RATIO_RADIUS;
        let cy = k / 10u + RATIO_RADIUS;
        var replicates = 0.0;
        var iid = 0.0;
        for (var dy = 0u; dy <= 2u * RATIO_RADIUS; dy++) {
            for (var dx = 0u; dx <= 2u * RATIO_RADIUS; dx++) {
                let e = tile_error[(cy + dy - RATIO_RADIUS) * TILE_ERROR_SIDE + cx + dx - RATIO_RADIUS];
                if e.x >= 0.0 && e.y >= 0.0 {
                    replicates += e.x;
                    iid += e.y;
                }
            }
        }
        let own = tile_error[cy * TILE_ERROR_SIDE + cx].y;
        let ratio = select(0.0, replicates / iid, iid > 0.0);
        let q = group_origin + vec2i(i32(k % 10u) - 1, i32(k / 10u) - 1);
        // Negative: outside the region (ignored); unknown: infinite (goes on).
        tile_decision[k] = select(select(F32_MAX, own * ratio, own >= 0.0), -1.0, !in_region(q));
    }
}

// A pixel goes on while it is under the render's sample end and the next sample would
// lower the decision error (the variance of the mean, v) of it or of a pixel in its 3×3
// neighbourhood by more than threshold² / adaptive_min_spp. One more sample of n lowers v = σ²/n by about v/n,
// so the rule is v > threshold² · n / adaptive_min_spp: at adaptive_min_spp samples the
// plain threshold, and a bar that rises with the samples a pixel has had. Stopping every
// pixel at one marginal gain spends samples as n ∝ σ, the allocation with the least mean
// squared error for the samples spent (Neyman's optimal allocation of stratified
// sampling, 1934); a fixed bar (v > threshold²) gives n ∝ σ² and over-spends on the
// noisiest pixels. The dilation keeps a pixel next to a noisy one from stopping because
// its own samples happened to agree.
fn needs_samples(index: u32, local: u32) -> bool {
    let taken = u32(accum_sq[index].w);
    if taken >= dispatch.sample_count {
        return false;
    }
    if taken < scene_info.adaptive_min_spp {
        return true;
    }
    let threshold = scene_info.adaptive_threshold;
    let limit = threshold * threshold * f32(taken) / f32(scene_info.adaptive_min_spp);
    let x = local % 8u;
    let y = local / 8u;
    for (var dy = 0u; dy < 3u; dy++) {
        for (var dx = 0u; dx < 3u; dx++) {
            if tile_decision[(y + dy) * 10u + x + dx] > limit {
                return true;
            }
        }
    }
    return false;
}
//#endif

// The region's tile (8×8 pixels, row-major) workgroup `linear` of the dispatch estimates:
// the linear'th entry of the round's list when the dispatch names one (list_count > 0),
// otherwise the linear'th tile; TILE_NONE past the list's end.
const TILE_NONE: u32 = 0xffffffffu;

fn estimated_tile(linear: u32) -> u32 {
//#if sampler_adaptive
    if dispatch.list_count > 0u {
        if linear >= dispatch.list_count {
            return TILE_NONE;
        }
        return atomicLoad(&estimate_tiles[tile_list_start(dispatch.estimate_round) + linear]);
    }
//#endif
    return linear;
}

//#if sampler_adaptive
fn tile_list_start(round: u32) -> u32 {
    return 2u + (round % 2u) * arrayLength(&tile_marks);
}

// Puts the 3×3 tiles around `tile` on the next round's list, each once.
fn list_tiles_around(tile: u32, tiles: vec2u) {
    let next = dispatch.estimate_round + 1u;
    let t = vec2i(vec2u(tile % tiles.x, tile / tiles.x));
    for (var dy = -1; dy <= 1; dy++) {
        for (var dx = -1; dx <= 1; dx++) {
            let q = t + vec2i(dx, dy);
            if any(q < vec2i(0)) || any(q >= vec2i(tiles)) {
                continue;
            }
            let neighbour = u32(q.y) * tiles.x + u32(q.x);
            if atomicExchange(&tile_marks[neighbour], next) != next {
                let slot = atomicAdd(&estimate_tiles[next % 2u], 1u);
                atomicStore(&estimate_tiles[tile_list_start(next) + slot], neighbour);
            }
        }
    }
}
//#endif

@compute @workgroup_size(8, 8, 1)
fn estimate(@builtin(workgroup_id) group: vec3u, @builtin(num_workgroups) groups: vec3u, @builtin(local_invocation_index) local: u32) {
    let tiles = (dispatch.tile_size + 7u) / 8u;
    let tile = estimated_tile(group.y * groups.x + group.x);
    let tile_xy = vec2u(tile % tiles.x, tile / tiles.x);
    let offset = tile_xy * 8u + vec2u(local % 8u, local / 8u);
    let p = vec2i(dispatch.tile_origin + offset);
    let inside = tile != TILE_NONE && all(offset < dispatch.tile_size);
    let index = film_index(vec2u(p));
//#if sampler_adaptive
    let group_origin = vec2i(dispatch.tile_origin + tile_xy * 8u);
    load_tile_error(group_origin, local);
    workgroupBarrier();
    decide_tile_error(group_origin, local);
    workgroupBarrier();
    let e2 = tile_error[(local / 8u + RATIO_RADIUS + 1u) * TILE_ERROR_SIDE + local % 8u + RATIO_RADIUS + 1u].x;
    let goes_on = inside && needs_samples(index, local);
    workgroup_active[local] = select(0u, 1u, goes_on);
//#else
    var e2 = -1.0;
    if inside {
        e2 = pixel_error2(index);
    }
//#endif
    workgroup_error[local] = select(vec2f(0.0), vec2f(e2, 1.0), inside && e2 >= 0.0);
    workgroupBarrier();
    // One invocation sums the workgroup's 64 figures: on a CPU driver each barrier of a
    // tree reduction costs more than the additions it spreads out.
    if local == 0u {
        var total = vec2f(0.0);
        for (var k = 0u; k < 64u; k++) {
            total += workgroup_error[k];
        }
        if tile != TILE_NONE {
            error_partials[tile] = total;
        }
//#if sampler_adaptive
        var count = 0u;
        for (var k = 0u; k < 64u; k++) {
            count += workgroup_active[k];
        }
        workgroup_base = atomicAdd(&active_count, count);
        if count > 0u {
            list_tiles_around(tile, tiles);
        }
//#endif
    }
//#if sampler_adaptive
    workgroupBarrier();
    // In row order within the workgroup, so neighbouring pixels render side by side.
    if goes_on {
        var slot = 0u;
        for (var k = 0u; k < local; k++) {
            slot += workgroup_active[k];
        }
        active_pixels[workgroup_base + slot] = index;
    }
//#endif
}
