// The film: what a render dispatch is asked to do and the per-pixel sums it adds to. Samples
// are added to each pixel in index order, so the sums do not depend on how a render is
// split into dispatches.

// A tile of pixels and samples `[sample_begin, sample_begin + sample_count)`; or, when
// `list_count` > 0, the adaptive sampler's active pixels `[list_begin, list_begin +
// list_count)` of `active_pixels`, each taking adaptive_round_samples from its own count
// on, never past sample `sample_count` (the render's sample end). The adaptive estimate
// reads `sample_count` as that end too: a pixel that has it takes no more.
struct Dispatch {
    tile_origin: vec2u,
    tile_size: vec2u,
    sample_begin: u32,
    sample_count: u32,
    list_begin: u32,
    list_count: u32,
    // The film covers the render's region only (a tile of a larger image allocates the
    // tile): film_index below maps an image pixel into it.
    film_origin: vec2u,
    film_width: u32,
    // The adaptive estimate's round (shaders/estimate.wgsl).
    estimate_round: u32,
}

@group(FRAME_GROUP) @binding(DISPATCH_BINDING) var<storage, read> dispatch: Dispatch;

// Where image pixel `pixel` (inside the render's region) keeps its sums.
fn film_index(pixel: vec2u) -> u32 {
    let q = pixel - dispatch.film_origin;
    return q.y * dispatch.film_width + q.x;
}

// The image pixel whose sums are at `index`: film_index's inverse.
fn film_pixel(index: u32) -> vec2u {
    return dispatch.film_origin + vec2u(index % dispatch.film_width, index / dispatch.film_width);
}
// Per pixel: (sum of r, g, b, samples kept), (sum of r^2, g^2, b^2, sample indices
// taken, kept or dropped as NaN) and (sum of r, g, b, samples kept) of the samples of
// replicate 1 (odd sample indices); replicate 0's sums are the difference.
@group(FRAME_GROUP) @binding(ACCUM_SUM_BINDING) var<storage, read_write> accum_sum: array<vec4f>;
@group(FRAME_GROUP) @binding(ACCUM_SQ_BINDING) var<storage, read_write> accum_sq: array<vec4f>;
@group(FRAME_GROUP) @binding(ACCUM_ODD_BINDING) var<storage, read_write> accum_odd: array<vec4f>;
//#if sampler_adaptive
// The adaptive sampler's pixels that still need samples (film indices: film_index).
@group(FRAME_GROUP) @binding(ACTIVE_PIXELS_BINDING) var<storage, read_write> active_pixels: array<u32>;
//#endif

//#if sampler_adaptive
// The samples an adaptive round adds to a pixel that has `taken`: a quarter more (at least
// 4, and even, so the two replicates stay balanced), up to the render's sample end. Each
// pixel grows from its own count, so one that resumes after the threshold was lowered
// (a target-error render) takes a step its own size. The host's rounds are sized by
// `progressive::adaptive_step`, the same rule at the largest count.
fn adaptive_round_samples(taken: u32) -> u32 {
    let quarter = (max(taken / ADAPTIVE_STEP_DIVISOR, ADAPTIVE_STEP_MIN) + 1u) & ~1u;
    return min(quarter, dispatch.sample_count - min(taken, dispatch.sample_count));
}
//#endif
