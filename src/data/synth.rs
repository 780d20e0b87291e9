//! The reference fish model that generates the embedded default Control (MODEL.md section 9).

/// Parameters of the persistent turning walker (defaults of MODEL.md section 9).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FishModelParams {
    /// Median speed exp(mu) (m/s).
    pub median_speed: f64,
    /// Standard deviation of the log-speed, sigma_l.
    pub sigma_log_speed: f64,
    /// Relaxation time of the log-speed, tau (s).
    pub tau: f64,
    /// Wall turning strength gamma_w (rad/s).
    pub gamma_wall: f64,
    /// Wall interaction length l_w (m).
    pub wall_length: f64,
    /// Attraction strength gamma_a (rad/s).
    pub gamma_att: f64,
    /// Attraction saturation distance d_sat (m).
    pub d_sat: f64,
    /// Attraction range r_att (m).
    pub r_att: f64,
    /// Repulsion strength gamma_r (rad/s).
    pub gamma_rep: f64,
    /// Repulsion distance d_rep (m).
    pub d_rep: f64,
    /// Alignment strength gamma_al (rad/s).
    pub gamma_ali: f64,
    /// Alignment range r_ali (m).
    pub r_ali: f64,
    /// Heading noise sigma_theta (rad/sqrt(s)).
    pub sigma_heading: f64,
    /// Half field of view for attraction (degrees).
    pub field_of_view_deg: f64,
    /// Each trial scales every gamma and mu by a factor uniform in [1 - v, 1 + v].
    pub group_variation: f64,
}

/// Validated settings of the synth stage (pipeline.toml `[synth]`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SynthSettings {
    /// Number of trials (seeds `seed .. seed + trials`).
    pub trials: usize,
    /// Agents per trial.
    pub agents: usize,
    /// Frames per trial.
    pub frames: usize,
    /// Seed of the first trial.
    pub seed: u64,
    /// Fraction of detections dropped in the written raw file.
    pub drop_fraction: f64,
    /// Standard deviation of the position noise added to the written raw file (m).
    pub noise_sd: f64,
    /// Scale of the written raw file (px per metre).
    pub px_per_m: f64,
    /// The model's parameters.
    pub model: FishModelParams,
}
