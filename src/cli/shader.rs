//! `prism shader`: the WGSL a scene gets, assembled from only the features it uses.

use prism::shader::Kernel;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ShaderArgs {
    /// The scene file.
    scene: PathBuf,
    /// Print the `trace` API kernel instead of the renderer.
    #[arg(long)]
    trace: bool,
}

pub fn run(args: &ShaderArgs) -> anyhow::Result<()> {
    let scene = prism::scene::load(&args.scene)?;
    let features = prism::gpu::flatten::scene_features(&scene);
    let kernel = if args.trace {
        Kernel::Trace
    } else {
        Kernel::Render
    };
    print!("{}", prism::shader::assemble(features, kernel));
    Ok(())
}
