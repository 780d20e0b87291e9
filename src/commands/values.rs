//! The command line's values of the library's closed sets of words ([`Choice`]): clap's
//! [`ValueEnum`], built from each enum's words, with the help of each value that `--help` lists
//! (the first line of each variant's documentation, as clap's derive wrote it). clap stays in this
//! layer and the binary: the library's enums only implement [`Choice`].

use clap::builder::PossibleValue;
use clap::ValueEnum;

use crate::calibrate::MethodName;
use crate::choice::Choice;
use crate::data::{FormatName, UnitsName};
use crate::export::Format as ExportFormat;
use crate::stats::{Alternative, PValueMethod};

/// `impl ValueEnum` for each type, its values' help given by an exhaustive `match` (a new value
/// does not compile until its help is written here).
macro_rules! value_enum {
    ($($ty:ty { $($variant:pat => $help:expr),* $(,)? })*) => {$(
        impl ValueEnum for $ty {
            fn value_variants<'a>() -> &'a [Self] {
                <$ty as Choice>::ALL
            }

            fn to_possible_value(&self) -> Option<PossibleValue> {
                let help: Option<&'static str> = match self { $($variant => $help),* };
                let value = PossibleValue::new(Choice::word(*self));
                Some(match help {
                    Some(help) => value.help(help),
                    None => value,
                })
            }
        }
    )*};
}

value_enum! {
    FormatName {
        FormatName::LongCsv => {
            Some("One row per frame and individual (column names from --columns / `columns`)")
        },
        FormatName::IdtrackerCsv => Some("idtracker.ai wide CSV"),
        FormatName::IdtrackerH5 => Some("idtracker.ai trajectories.h5"),
        FormatName::IdtrackerNpy => Some("idtracker.ai trajectories.npy"),
        FormatName::TrexCsv => Some("TRex CSV, one file per individual"),
        FormatName::TrexNpz => Some("TRex NPZ, one file per individual"),
        FormatName::PerFishCsv => Some("Frame,X,Y CSV, one file per individual"),
        FormatName::Npy => Some("NumPy array (frames, individuals, 2)"),
        FormatName::Auto => Some("Guess from the file name and contents"),
    }
    UnitsName {
        UnitsName::M => Some("Metres"),
        UnitsName::Cm => Some("Centimetres"),
        UnitsName::Px => Some("Pixels (with --scale / `px_per_m`)"),
        UnitsName::Arena => Some("Units in which the arena measures `arena_size` (pipeline.toml only)"),
    }
    Alternative {
        Alternative::TwoSided => Some("The two distributions differ (the default)"),
        Alternative::Less => Some("The first sample tends to be smaller"),
        Alternative::Greater => Some("The first sample tends to be larger"),
    }
    PValueMethod {
        PValueMethod::Auto => Some(
            "Exact unless both samples have more than 8 values or the pooled sample has ties, \
             then asymptotic (docs/model.md section 8; scipy's `_mwu_choose_method`). Never in a result",
        ),
        PValueMethod::Exact => Some(
            "The exact null distribution of U (with ties, of the untied ranks, as scipy: \
             conservative)",
        ),
        PValueMethod::Asymptotic => Some(
            "The normal approximation with tie-corrected variance and continuity correction 0.5",
        ),
    }
    ExportFormat {
        ExportFormat::C => Some("`shoal_controller.h` and `shoal_controller.c` (C99, no allocation)"),
        ExportFormat::Onnx => Some("`shoal_controller.onnx` (the MLP: Gemm, Tanh, Gemm, Tanh; opset 13)"),
        ExportFormat::Json => Some("`shoal_controller.json` (genome, layout, settings, input table)"),
    }
    MethodName {
        // The registered methods (not an enum): no help of their own.
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// clap's values are the library's words, in the same order, and parse back.
    fn same_words<T: Choice + ValueEnum + PartialEq + std::fmt::Debug>() {
        let clap: Vec<String> = T::value_variants()
            .iter()
            .map(|v| v.to_possible_value().unwrap().get_name().to_string())
            .collect();
        assert_eq!(clap, T::words());
        for &v in T::ALL {
            assert_eq!(<T as ValueEnum>::from_str(v.word(), false), Ok(v));
        }
    }

    #[test]
    fn the_command_lines_values_are_the_librarys_words() {
        same_words::<FormatName>();
        same_words::<UnitsName>();
        same_words::<Alternative>();
        same_words::<PValueMethod>();
        same_words::<ExportFormat>();
        same_words::<MethodName>();
        assert!(<FormatName as ValueEnum>::from_str("csv", false).is_err());
    }
}
