// The render's counters (GpuCounters on the host, src/gpu/layout.rs, which also fixes the
// COUNT_* slots and COUNTER_* word offsets in the header): (low, high) u32 pairs of camera,
// shadow and secondary rays, NaN/Inf samples, pruned and dropped branches; the largest
// branch weight and leaf-weight sum as f32 bits; the first pixel with a NaN/Inf sample.
@group(FRAME_GROUP) @binding(COUNTERS_BINDING) var<storage, read_write> counters: array<atomic<u32>, COUNTER_WORDS>;

// One per count slot, then the two maxima: a workgroup's sums before they go to `counters`.
var<workgroup> workgroup_counts: array<atomic<u32>, COUNTS + 2u>;

// Counts of one thread, flushed once per dispatch. Maxima are non-negative f32 bits.
struct RayCounts {
    n: array<u32, COUNTS>,
    max_branch_weight: u32,
    max_weight_sum: u32,
}

// 64-bit counters from u32 atomics: carry into the high word when the low word wraps.
fn add_counter(slot: u32, amount: u32) {
    let old = atomicAdd(&counters[2u * slot], amount);
    if old + amount < old {
        atomicAdd(&counters[2u * slot + 1u], 1u);
    }
}

// Adds one thread's counts to its workgroup's, and the workgroup's to the counters (its
// threads share the slots, whatever their number): a few atomics per workgroup instead of
// per thread. Every thread of the workgroup, `threads` of them, must call it (it holds a
// barrier).
fn flush_counts(counts: RayCounts, local: u32, threads: u32) {
    for (var k = 0u; k < COUNTS; k++) {
        if counts.n[k] != 0u {
            atomicAdd(&workgroup_counts[k], counts.n[k]);
        }
    }
    atomicMax(&workgroup_counts[COUNTS], counts.max_branch_weight);
    atomicMax(&workgroup_counts[COUNTS + 1u], counts.max_weight_sum);
    workgroupBarrier();
    for (var slot = local; slot < COUNTS + 2u; slot += threads) {
        if slot < COUNTS {
            add_counter(slot, atomicLoad(&workgroup_counts[slot]));
        } else if slot == COUNTS {
            atomicMax(&counters[COUNTER_MAX_BRANCH_WEIGHT], atomicLoad(&workgroup_counts[slot]));
        } else {
            atomicMax(&counters[COUNTER_MAX_WEIGHT_SUM], atomicLoad(&workgroup_counts[slot]));
        }
    }
}

// Keeps the first pixel (in row-major order) with a NaN/Inf sample: atomicMax of its
// complement, so 0 means none.
fn note_nan_pixel(pixel: vec2u) {
    atomicMax(&counters[COUNTER_FIRST_NAN_PIXEL], 0xffffffffu - (pixel.y * scene_info.width + pixel.x));
}
