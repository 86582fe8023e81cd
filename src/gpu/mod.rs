//! The GPU-facing form of a scene: plain `#[repr(C)]` buffers and the feature set that picks
//! the shader code. No wgpu here; `render` uploads what this produces.

pub mod bindings;
pub mod features;
pub mod flatten;
pub mod layout;

pub use features::{Feature, Features};
pub use flatten::{GpuScene, flatten};
