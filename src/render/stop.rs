//! The stop rules a caller asks for (`prism render --target-error/--time-limit`, the
//! Python module's `target_error`/`time_limit`), checked and set on [`RenderOptions`] in
//! one place so every front end refuses the same values with the same messages.

use super::progressive::RenderOptions;
use crate::error::{Error, Result};

/// Smallest error a render may be asked to reach: the film's f32 sums round each sample by
/// about 6e-8 of its value, so estimates below about 1e-6 of a unit-bright image say more
/// about rounding than about noise, and such a target would only ever stop at the cap.
pub const MIN_ERROR_TARGET: f64 = 1e-6;

/// The sample cap of a render that stops on a target error or a time limit and was given
/// no sample count.
pub const EARLY_STOP_SPP_CAP: u32 = 1 << 16;

/// Checks an error target (`--target-error`, `--adaptive-threshold`) and makes it f32;
/// `option` names it in the message.
pub fn error_target(option: &str, e: f64) -> Result<f32> {
    if !(e > 0.0 && e.is_finite()) {
        return Err(Error::Usage(format!(
            "{option} {e}: expected a positive number"
        )));
    }
    if e < MIN_ERROR_TARGET {
        return Err(Error::Usage(format!(
            "{option} {e:e}: below {MIN_ERROR_TARGET:e}, where the f32 film's rounding (about 6e-8 per sample) outweighs the noise an estimate could measure; ask for at least {MIN_ERROR_TARGET:e}"
        )));
    }
    Ok(e as f32)
}

/// What the caller asked for, before checking. The messages name the command-line flags.
#[derive(Debug, Clone, Copy, Default)]
pub struct StopRules {
    pub target_error: Option<f64>,
    pub time_limit: Option<f64>,
    pub adaptive_threshold: Option<f64>,
    /// Whether the caller set the sample count: if not, a stop rule runs to
    /// [`EARLY_STOP_SPP_CAP`] instead of the scene's spp.
    pub spp_given: bool,
}

impl StopRules {
    /// Checks the rules and sets them on `options` (whose other settings are final): the
    /// adaptive sampler's threshold follows the target error unless given.
    pub fn apply(&self, options: &mut RenderOptions) -> Result<()> {
        options.target_error = self
            .target_error
            .map(|e| error_target("--target-error", e))
            .transpose()?;
        options.time_limit = self.time_limit;
        if self.time_limit.is_some_and(|t| !(t > 0.0 && t.is_finite())) {
            return Err(Error::Usage(
                "--time-limit must be a positive number of seconds".into(),
            ));
        }
        if let Some(t) = self.adaptive_threshold {
            options.settings.adaptive_threshold = error_target("--adaptive-threshold", t)?;
        } else if let Some(t) = options.target_error {
            options.settings.adaptive_threshold = t;
        }
        if (self.target_error.is_some() || self.time_limit.is_some()) && !self.spp_given {
            // With a stop rule the sample count is only a cap.
            options.settings.spp = EARLY_STOP_SPP_CAP;
        }
        Ok(())
    }
}
