// Pinhole camera: a ray through a point of the pixel given in [0, 1)^2 pixel coordinates.

fn camera_ray(pixel: vec2u, offset: vec2f) -> Ray {
    let size = vec2f(f32(scene_info.width), f32(scene_info.height));
    let film = (vec2f(pixel) + offset) / size;
    let x = (2.0 * film.x - 1.0) * scene_info.tan_half_fov_y * scene_info.aspect;
    let y = (1.0 - 2.0 * film.y) * scene_info.tan_half_fov_y;
    let d = scene_info.camera_forward + x * scene_info.camera_right + y * scene_info.camera_up;
    return Ray(scene_info.camera_position, normalize(d));
}
