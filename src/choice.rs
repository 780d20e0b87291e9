//! Closed sets of words: the enums named by the same words on the command line and in
//! pipeline.toml (a tracker format, a unit, a test's alternative, ...). Each such enum lists its
//! values and their words once, in its own module, by implementing [`Choice`]; the configuration
//! reads pipeline.toml's words through it, and the command line's parser (clap, which only the
//! `commands` layer and the binary see) builds its values, their help and its error messages
//! from it (`crate::commands::values`).

/// A closed set of values, each named by one word.
pub trait Choice: Copy + Sized + 'static {
    /// Every value, in the order that help and error messages list them.
    const ALL: &'static [Self];

    /// The value's word.
    fn word(self) -> &'static str;

    /// The value named exactly `word`, if any.
    fn from_word(word: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.word() == word)
    }

    /// Every value's word, in the order of [`Choice::ALL`].
    fn words() -> Vec<&'static str> {
        Self::ALL.iter().map(|v| v.word()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq)]
    enum Side {
        Left,
        Right,
    }

    impl Choice for Side {
        const ALL: &'static [Side] = &[Side::Left, Side::Right];

        fn word(self) -> &'static str {
            match self {
                Side::Left => "left",
                Side::Right => "right",
            }
        }
    }

    #[test]
    fn words_name_their_values_exactly() {
        assert_eq!(Side::words(), ["left", "right"]);
        assert_eq!(Side::from_word("right"), Some(Side::Right));
        assert_eq!(Side::from_word("Right"), None);
        assert_eq!(Side::from_word(""), None);
    }
}
