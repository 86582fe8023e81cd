// Pinhole or thin-lens camera: a ray through a film position given in pixels. With an
// aperture the origin moves on the lens disk and the ray aims at the point of the plane
// in focus that the pinhole ray would meet.

fn camera_ray(film_px: vec2f, lens_u: vec2f) -> Ray {
    let size = vec2f(f32(scene_info.width), f32(scene_info.height));
    let film = film_px / size;
    let x = (2.0 * film.x - 1.0) * scene_info.tan_half_fov_y * scene_info.aspect;
    let y = (1.0 - 2.0 * film.y) * scene_info.tan_half_fov_y;
    let d = scene_info.camera_forward + x * scene_info.camera_right + y * scene_info.camera_up;
//#if depth_of_field
    if scene_info.aperture > 0.0 {
        // d has unit length along the view axis, so the focus point is at focus_distance * d.
        let focus = scene_info.camera_position + scene_info.focus_distance * d;
        let lens = scene_info.aperture * concentric_disk(lens_u);
        let origin = scene_info.camera_position + lens.x * scene_info.camera_right + lens.y * scene_info.camera_up;
        return Ray(origin, normalize(focus - origin));
    }
//#endif
    return Ray(scene_info.camera_position, normalize(d));
}
