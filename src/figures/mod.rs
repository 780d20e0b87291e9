//! The paper's figures (Cazenille, Bredeche & Halloy 2019), drawn with plotters into a PNG
//! (300 dpi) and an SVG each, with an embedded font so that no system font is needed.
//!
//! Every figure is a function taking plain data, so it knows nothing of artefacts or the cache:
//! trajectories and presence (docs/model.md sections 1 to 3), scores with significance (sections 4
//! and 8), the histograms behind the scores (section 3), convergence and the CVT-MAP-Elites
//! archive (section 7). Each writes `dir/stem.png` and `dir/stem.svg` and returns their paths.
//! Cases take the Okabe-Ito colours in order (the first, conventionally the Control, is black);
//! the convergence figure, which has no Control, starts at the second colour so that each method
//! keeps its colour across figures. Values use viridis. Both palettes are colour-blind-safe.

mod archive;
mod convergence;
mod generalisation;
mod histograms;
mod mixed;
mod pdf;
mod presence;
mod scores;
mod style;
mod trajectories;

pub use archive::{archive, ArchiveInput, Elite};
pub use convergence::{convergence, ConvergenceInput, ConvergenceMethod};
pub use generalisation::{generalisation, GapMethod, GapPoint, GeneralisationInput};
pub use histograms::{histograms, HistogramCase, HistogramPanel, HistogramsInput, Spread};
pub use mixed::{mixed_tracks, MixedTracksCase, MixedTracksInput};
pub use presence::{presence, PresenceCase, PresenceInput};
pub use scores::{scores, significance_stars, ScoreBand, ScoreCase, ScoresInput, SignificanceMark};
pub(crate) use style::summary_of_finite;
pub use style::{case_colour, viridis, FigureFiles, DPI, OKABE_ITO};
pub use trajectories::{trajectories, TrajectoriesInput, TrajectoryCase};

use crate::Error;

/// An error about the input of figure `figure`.
fn invalid(figure: &str, message: impl std::fmt::Display) -> Error {
    Error::Other(format!("figure `{figure}`: {message}"))
}

/// Refuses a figure without any case to draw.
fn check_cases(figure: &str, cases: usize) -> crate::Result<()> {
    if cases == 0 {
        Err(invalid(figure, "no case to draw; give at least one"))
    } else {
        Ok(())
    }
}

/// Refuses an arena panel whose arena has no positive finite size.
fn check_arena(figure: &str, arena: crate::data::Arena) -> crate::Result<()> {
    let crate::data::Arena { width, height } = arena;
    if width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0 {
        Ok(())
    } else {
        Err(invalid(
            figure,
            format!("the arena must have a positive finite size, got {width} x {height} m"),
        ))
    }
}
