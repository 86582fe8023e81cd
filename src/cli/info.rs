//! `prism info`: the adapters, their limits and features.

use prism::render::GpuOptions;
use prism::{Error, say};

pub fn run(options: &GpuOptions) -> anyhow::Result<()> {
    let adapters = prism::render::list_adapters(options.backend.as_deref())?;
    if adapters.is_empty() {
        return Err(Error::NoGpu(prism::render::device::NO_ADAPTER_HINT.into()).into());
    }
    for a in adapters {
        let i = &a.info;
        say!(
            "{} ({:?}, {:?}) driver {} {}",
            i.name,
            i.device_type,
            i.backend,
            i.driver,
            i.driver_info
        );
        if let Some(warning) = prism::render::device::outdated_driver_warning(i) {
            say!("  warning: {warning}");
        }
        let l = &a.limits;
        say!(
            "  max_storage_buffer_binding_size {}",
            l.max_storage_buffer_binding_size
        );
        say!("  max_buffer_size {}", l.max_buffer_size);
        say!(
            "  max_compute_workgroup_size {}x{}x{}, invocations {}",
            l.max_compute_workgroup_size_x,
            l.max_compute_workgroup_size_y,
            l.max_compute_workgroup_size_z,
            l.max_compute_invocations_per_workgroup
        );
        say!(
            "  max_compute_workgroups_per_dimension {}",
            l.max_compute_workgroups_per_dimension
        );
        say!("  max_texture_dimension_2d {}", l.max_texture_dimension_2d);
        let most = prism::render::session::max_film_pixels(l);
        let side = (most as f64).sqrt().floor();
        say!(
            "  largest render: {most} pixels (e.g. {side}x{side}; larger images as --tile-region shards)"
        );
        let t = prism::render::dispatch::Tuning::for_adapter(i.device_type, i.subgroup_max_size);
        say!(
            "  subgroup size {}..{}; renders use: workgroup {}x{}, tiles of {}², dispatches of {} s",
            i.subgroup_min_size,
            i.subgroup_max_size,
            t.render_workgroup[0],
            t.render_workgroup[1],
            t.tile_size,
            t.dispatch_seconds
        );
        let mut names: Vec<String> = a
            .features
            .iter_names()
            .map(|(name, _)| name.to_lowercase())
            .collect();
        names.sort();
        say!("  features: {}", names.join(", "));
    }
    Ok(())
}
