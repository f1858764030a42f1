//! Instruction-set variants: the kernel's computations (the refinement's stages and the
//! reconstructors' cores this module binds) compiled again for x86-64-v3 (AVX2) and x86-64-v4
//! (AVX-512), and chosen on the first call by what the processor has.
//!
//! A wheel is built for the x86-64 baseline (SSE2), which every such processor runs; the
//! refinement's passes over the pilot (the gradient's binary32 square roots, the exact tau's
//! conversions to 63-bit integers and its sums, the draw's 64-bit multiplies) and the
//! reconstructors' passes over the image vectorise two or four times wider with AVX2 or AVX-512,
//! and AVX-512DQ converts between binary64 and 64-bit integers in vector lanes, which SSE2 and
//! AVX2 cannot. The kernel crate stays free of
//! `unsafe`: its stages are inlined into the caller (its feature `inline-stages`), and this
//! module compiles that caller, a closure, inside a function with the set's `#[target_feature]`.
//!
//! The variants compute the same bits: the kernel's arithmetic is integer or IEEE 754 binary32
//! and binary64 operations in an order its code fixes, which no instruction set changes (Rust
//! contracts no multiply and add into a fused one, and reassociates no sum). Tests run every
//! variant the machine has: the refinement against the numpy reference, the reconstructors'
//! cores against the baseline variant (tests/test_instruction_sets.py).

use std::sync::atomic::{AtomicU8, Ordering};

/// An instruction set the kernel's computations are compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum InstructionSet {
    /// The target's baseline (SSE2 on x86-64): what the wheel is built for.
    Baseline = 0,
    /// x86-64-v3: AVX2, FMA, BMI1/2, LZCNT, MOVBE and the v2 set (SSE4.2, POPCNT).
    X86_64V3 = 1,
    /// x86-64-v4: v3 and AVX-512 F, BW, CD, DQ, VL.
    X86_64V4 = 2,
}

impl InstructionSet {
    /// Every variant, the widest first.
    pub(crate) const ALL: [InstructionSet; 3] = [InstructionSet::X86_64V4, InstructionSet::X86_64V3, InstructionSet::Baseline];

    /// The name Python sees (the psABI level names).
    pub(crate) fn name(self) -> &'static str {
        match self {
            InstructionSet::Baseline => "baseline",
            InstructionSet::X86_64V3 => "x86-64-v3",
            InstructionSet::X86_64V4 => "x86-64-v4",
        }
    }

    /// The variant called `name`, if there is one.
    pub(crate) fn named(name: &str) -> Option<InstructionSet> {
        InstructionSet::ALL.into_iter().find(|set| set.name() == name)
    }

    /// Whether this processor runs the variant (detected at run time).
    pub(crate) fn supported(self) -> bool {
        match self {
            InstructionSet::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            InstructionSet::X86_64V3 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
                    && std::arch::is_x86_feature_detected!("bmi1")
                    && std::arch::is_x86_feature_detected!("bmi2")
                    && std::arch::is_x86_feature_detected!("lzcnt")
                    && std::arch::is_x86_feature_detected!("movbe")
                    && std::arch::is_x86_feature_detected!("popcnt")
                    && std::arch::is_x86_feature_detected!("sse4.2")
            }
            #[cfg(target_arch = "x86_64")]
            InstructionSet::X86_64V4 => {
                InstructionSet::X86_64V3.supported()
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512cd")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }
}

/// No variant chosen yet: the first call picks the widest supported.
const UNCHOSEN: u8 = u8::MAX;

static CHOSEN: AtomicU8 = AtomicU8::new(UNCHOSEN);

/// The variant in use: the widest this processor runs, unless [`choose`] said otherwise.
pub(crate) fn chosen() -> InstructionSet {
    let stored = CHOSEN.load(Ordering::Relaxed);
    if let Some(set) = InstructionSet::ALL.into_iter().find(|&set| set as u8 == stored) {
        return set;
    }
    let widest = InstructionSet::ALL.into_iter().find(|set| set.supported()).unwrap_or(InstructionSet::Baseline);
    CHOSEN.store(widest as u8, Ordering::Relaxed);
    widest
}

/// Use `set` from now on; false (nothing changed) when this processor does not run it.
pub(crate) fn choose(set: InstructionSet) -> bool {
    if !set.supported() {
        return false;
    }
    CHOSEN.store(set as u8, Ordering::Relaxed);
    true
}

/// `work()` compiled for the chosen variant. Whatever `work` calls from the kernel with the
/// feature `inline-stages` is inlined into it, and so compiled for that variant too.
#[inline(always)]
pub(crate) fn run<R>(work: impl FnOnce() -> R) -> R {
    match chosen() {
        // SAFETY: chosen() returns a variant only when supported() detected every feature it
        // enables on this processor.
        #[cfg(target_arch = "x86_64")]
        InstructionSet::X86_64V4 => unsafe { run_x86_64_v4(work) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        InstructionSet::X86_64V3 => unsafe { run_x86_64_v3(work) },
        _ => work(),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,movbe,popcnt,sse4.2")]
unsafe fn run_x86_64_v3<R>(work: impl FnOnce() -> R) -> R {
    work()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,movbe,popcnt,sse4.2,avx512f,avx512bw,avx512cd,avx512dq,avx512vl")]
unsafe fn run_x86_64_v4<R>(work: impl FnOnce() -> R) -> R {
    work()
}
