//! The instruction sets of the hot loops: the one place that asks the CPU what it has and reads
//! `SHOAL_SIMD`.
//!
//! Each hot loop (the engine's steps in `sim`, the metrics accumulator in `metrics`, CMA-ES's
//! linear algebra in `calibrate::linalg`) is compiled several times with `#[target_feature]` and
//! dispatches on the [`InstructionSet`] that [`InstructionSet::detect`] gives: the widest this CPU
//! has, capped by the environment variable `SHOAL_SIMD` (`avx2` or `baseline`; other values are
//! ignored). The cap is a knob to compare speeds: it cannot change results, since every loop gives
//! the same bits on every set (its arithmetic is correctly rounded and its multiply-adds are
//! always fused, an FMA instruction or a correctly rounded library call).

use std::sync::OnceLock;

/// Instruction sets the hot loops can run with, widest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InstructionSet {
    /// AVX-512F with FMA (x86-64).
    Avx512,
    /// AVX2 with FMA (x86-64).
    Avx2,
    /// Whatever the build targets (SSE2 on x86-64, where each fused multiply-add is a
    /// correctly rounded library call: the same bits, many times slower).
    Baseline,
}

/// [`InstructionSet::detect`]'s answer, worked out once.
static DETECTED: OnceLock<InstructionSet> = OnceLock::new();

impl InstructionSet {
    /// The widest instruction set of this CPU, or of `SHOAL_SIMD` (`avx2` or `baseline`) when
    /// that environment variable caps it: a knob to compare speeds, which cannot change results
    /// (every set gives the same bits); other values are ignored. Read once per process.
    pub fn detect() -> InstructionSet {
        *DETECTED.get_or_init(|| {
            let cap = std::env::var("SHOAL_SIMD").unwrap_or_default();
            if cap == "baseline" {
                return InstructionSet::Baseline;
            }
            #[cfg(target_arch = "x86_64")]
            {
                let fma = std::arch::is_x86_feature_detected!("fma");
                if cap != "avx2" && fma && std::arch::is_x86_feature_detected!("avx512f") {
                    return InstructionSet::Avx512;
                }
                if fma && std::arch::is_x86_feature_detected!("avx2") {
                    return InstructionSet::Avx2;
                }
            }
            InstructionSet::Baseline
        })
    }

    /// [`InstructionSet::detect`] for a loop whose AVX-512 version also needs the VL, DQ and BW
    /// extensions (the narrowing of 64-bit to 32-bit lanes and the masks of the metrics
    /// accumulator) and whose AVX2 version needs no FMA: AVX-512 only with those extensions,
    /// else AVX2 where the CPU has it, under the same cap.
    pub fn detect_avx512_vl_dq_bw() -> InstructionSet {
        let set = InstructionSet::detect();
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            if set == InstructionSet::Avx512
                && has!("avx512vl")
                && has!("avx512dq")
                && has!("avx512bw")
            {
                return InstructionSet::Avx512;
            }
            if set != InstructionSet::Baseline && has!("avx2") {
                return InstructionSet::Avx2;
            }
        }
        InstructionSet::Baseline
    }

    /// Every instruction set this CPU can run (AVX-512F and AVX2 with FMA), widest first,
    /// whatever `SHOAL_SIMD` says: for the tests that every set gives the same bits.
    #[cfg(test)]
    pub(crate) fn available() -> Vec<InstructionSet> {
        let mut sets = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::arch::is_x86_feature_detected!("fma");
            if fma && std::arch::is_x86_feature_detected!("avx512f") {
                sets.push(InstructionSet::Avx512);
            }
            if fma && std::arch::is_x86_feature_detected!("avx2") {
                sets.push(InstructionSet::Avx2);
            }
        }
        sets.push(InstructionSet::Baseline);
        sets
    }
}
