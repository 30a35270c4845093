//! Kernels in a second build for CPUs with AVX2, chosen at run time.
//!
//! [`avx2_build!`](crate::avx2_build) defines a function that runs an
//! `#[inline(always)]` body either as compiled for the baseline `x86_64`
//! target (two doubles per vector register) or, where the CPU reports AVX2,
//! compiled once more with AVX2 enabled (four). FMA is not enabled, and Rust
//! never fuses a product and a sum on its own, so both builds execute the
//! same IEEE operations on the same operands in the same order: the results
//! are bit for bit equal, only more of the independent operations run side
//! by side. What changes is speed, never a number (each use has a test that
//! compares the two builds bit for bit).

/// Whether this CPU runs the AVX2 builds (cached by the standard library
/// after the first call; always `false` off `x86_64`). Inlined into every
/// kernel it dispatches: one load and test of the cached flags.
#[inline]
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// `fn name(args) -> ret => body;` defines `name`, which calls `body` (an
/// `#[inline(always)]` function of the same arguments) in its AVX2 build where
/// [`avx2`](crate::wide::avx2) says the CPU has it, else in the baseline build.
/// Calling `body` directly from baseline code runs the baseline build (what
/// the tests compare `name` with).
#[macro_export]
macro_rules! avx2_build {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $body:path;) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn wide($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                if $crate::wide::avx2() {
                    // SAFETY: the CPU has AVX2, checked just above
                    return unsafe { wide($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}
