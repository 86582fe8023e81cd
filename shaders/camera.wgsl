// Pinhole or thin-lens camera: a ray through a film position given in pixels. With an
// aperture the origin moves on the lens disk and the ray aims at the point of the plane
// in focus that the pinhole ray would meet.

fn camera_ray(film_px: vec2f, lens_u: vec2f) -> Ray {
    let size = vec2f(f32(scene_info.width), f32(scene_info.height));
    let film = film_px / size;
    let x = (2.0 * film.x - 1.0) * frame_info.tan_half_fov_y * frame_info.aspect;
    let y = (1.0 - 2.0 * film.y) * frame_info.tan_half_fov_y;
    let d = frame_info.camera_forward + x * frame_info.camera_right + y * frame_info.camera_up;
//#if depth_of_field
    if frame_info.aperture > 0.0 {
        // d has unit length along the view axis, so the focus point is at focus_distance * d.
        let focus = frame_info.camera_position + frame_info.focus_distance * d;
        let lens = frame_info.aperture * concentric_disk(lens_u);
        let origin = frame_info.camera_position + lens.x * frame_info.camera_right + lens.y * frame_info.camera_up;
        return Ray(origin, normalize(focus - origin));
    }
//#endif
    return Ray(frame_info.camera_position, normalize(d));
}
