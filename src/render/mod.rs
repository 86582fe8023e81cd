//! Everything that talks to wgpu: the device, scene upload, the render loop, the trace API.

pub mod aov;
mod buffers;
pub mod checkpoint;
mod counts;
pub mod device;
pub mod dispatch;
pub mod merge;
pub mod probe;
pub mod progressive;
pub mod session;
pub mod stats;
pub mod stop;
pub mod trace;

pub use counts::RayCounts;
pub use device::{Gpu, GpuOptions, list_adapters};
pub use progressive::{Accumulation, RenderOptions, StopReason, estimated_rmse, render};
pub use session::Session;
pub use stats::{MergeStats, RenderPlan, RenderStats, ThisRun};
pub use trace::trace;
