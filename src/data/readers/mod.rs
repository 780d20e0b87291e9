//! Readers of tracker formats. Each returns raw trials in source units (NaN for gaps).
