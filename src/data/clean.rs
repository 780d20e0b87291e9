//! Cleaning tracked data into complete trials (MODEL.md section 6).

/// Validated settings of the clean stage (pipeline.toml `[clean]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CleanSettings {
    /// Detections implying a speed above this are dropped (m/s).
    pub max_speed: f64,
    /// Gaps of at most this many frames are filled by linear interpolation.
    pub max_gap: usize,
    /// A trial split at a longer gap keeps only parts of more than this many frames.
    pub min_trial_frames: usize,
    /// Centred moving-average window in frames (odd); 0 or 1 is off.
    pub smoothing_window: usize,
}
