// The stack of media (materials) a ray is inside, for the refractive index on each side
// of a surface and the absorption along the ray; its depth is the host's MEDIA_DEPTH.
// Included with reflection or transparency.

// The media a ray is inside, innermost last (material ids), for n1/n2 and absorption.
struct Media {
    ids: array<u32, MEDIA_DEPTH>,
    count: u32,
}

fn media_top(media: Media) -> u32 {
    if media.count == 0u {
        return NONE;
    }
    return media.ids[media.count - 1u];
}

fn media_ior(media: Media) -> f32 {
    let top = media_top(media);
    return select(material_record(top).ior, 1.0, top == NONE);
}

// Enters material `id` (push) or, if the ray is inside it already, leaves it (remove).
fn media_toggle(media: Media, id: u32) -> Media {
    var out = media;
    for (var i = 0u; i < media.count; i++) {
        if media.ids[i] == id {
            for (var k = i; k + 1u < media.count; k++) {
                out.ids[k] = media.ids[k + 1u];
            }
            out.count = media.count - 1u;
            return out;
        }
    }
    if media.count < MEDIA_DEPTH {
        out.ids[media.count] = id;
        out.count = media.count + 1u;
    }
    return out;
}
