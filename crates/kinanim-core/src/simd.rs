//! The widest vector instructions the processor has, chosen once at run time.
//!
//! The hot loops (the filters, the residual curve, the angle pass, atan2) are compiled three
//! times, for AVX-512F, for AVX2 and for neither, and [`widest_simd!`](crate::widest_simd)
//! picks one copy by [`width`]. AVX-512F brings FMA with it, but Rust never fuses a multiply
//! and an add it was not asked to (`mul_add`), and the loops ask for none: every copy does the
//! same IEEE operations and gives the same bits, so the output never depends on the machine.

use std::sync::OnceLock;

/// The vector instructions a copy is compiled for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Width {
    /// No instruction set beyond the build's own (SSE2 on x86-64).
    Baseline,
    Avx2,
    Avx512,
}

impl Width {
    fn from_name(name: &str) -> Option<Width> {
        match name.trim().to_ascii_lowercase().as_str() {
            "none" | "baseline" => Some(Width::Baseline),
            "avx2" => Some(Width::Avx2),
            "avx512" | "avx512f" => Some(Width::Avx512),
            _ => None,
        }
    }
}

/// The widest the processor has (found once), no wider than `KINANIM_SIMD` (`none`, `avx2` or
/// `avx512`) when that is set: a cap for a processor that slows down in wide registers, and for
/// tests of every copy. Another value of `KINANIM_SIMD` caps nothing.
pub fn width() -> Width {
    static WIDTH: OnceLock<Width> = OnceLock::new();
    *WIDTH.get_or_init(|| {
        let cap = std::env::var("KINANIM_SIMD").ok().and_then(|v| Width::from_name(&v)).unwrap_or(Width::Avx512);
        detected().min(cap)
    })
}

/// What is wrong with `KINANIM_SIMD`, when it is set to none of its names (it is then ignored):
/// for the program to say so.
pub fn env_warning() -> Option<String> {
    let v = std::env::var_os("KINANIM_SIMD")?;
    match v.to_str().and_then(Width::from_name) {
        Some(_) => None,
        None => Some(format!(
            "KINANIM_SIMD={:?} is not none, avx2 or avx512: ignored (the widest the processor has is used)",
            v.to_string_lossy()
        )),
    }
}

fn detected() -> Width {
    #[cfg(target_arch = "x86_64")]
    {
        // What enabling `avx512f` enables with it, each checked (a virtual machine may hide one).
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("f16c")
        {
            return Width::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            return Width::Avx2;
        }
    }
    Width::Baseline
}

/// Defines `fn NAME(ARGS) -> RET` that runs `BODY(ARGS)` compiled for the [`width`] chosen:
/// AVX-512F, AVX2 or neither. `BODY` is `#[inline(always)]`, so each copy is vectorized for its
/// own instructions.
///
/// ```
/// #[inline(always)]
/// fn sum_body(x: &[f64]) -> f64 {
///     x.iter().sum()
/// }
/// kinanim_core::widest_simd!(fn sum(x: &[f64]) -> f64 => sum_body);
/// assert_eq!(sum(&[1.0, 2.0]), 3.0);
/// ```
#[macro_export]
macro_rules! widest_simd {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $body:ident) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                unsafe fn __widest_simd_avx512($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                unsafe fn __widest_simd_avx2($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                match $crate::simd::width() {
                    // SAFETY: `width` says AVX-512 only where the processor has AVX-512F and
                    // what it implies (AVX2, FMA, F16C), all the copy enables.
                    $crate::simd::Width::Avx512 => return unsafe { __widest_simd_avx512($($arg),*) },
                    // SAFETY: as above, for AVX2.
                    $crate::simd::Width::Avx2 => return unsafe { __widest_simd_avx2($($arg),*) },
                    $crate::simd::Width::Baseline => {}
                }
            }
            $body($($arg),*)
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cap_is_read_by_name_and_never_widens() {
        assert_eq!(Width::from_name(" AVX2 "), Some(Width::Avx2));
        assert_eq!(Width::from_name("none"), Some(Width::Baseline));
        assert_eq!(Width::from_name("avx512"), Some(Width::Avx512));
        assert_eq!(Width::from_name("sse9"), None);
        assert!(width() <= detected());
    }

    /// `KINANIM_SIMD` is what every copy's choice reads: this test binary run again with each
    /// cap chooses no wider ([`a_child_sees_its_cap`] in the child).
    #[test]
    fn the_cap_in_the_environment_is_the_width_chosen() {
        let exe = std::env::current_exe().unwrap();
        for cap in ["none", "avx2", "avx512"] {
            let out = std::process::Command::new(&exe)
                .args(["--ignored", "--exact", "simd::tests::a_child_sees_its_cap", "--nocapture"])
                .env("KINANIM_SIMD", cap)
                .env("KINANIM_SIMD_CHILD", cap)
                .output()
                .unwrap();
            let said = String::from_utf8_lossy(&out.stdout);
            assert!(out.status.success() && said.contains("1 passed"), "cap {cap}: {said}");
        }
    }

    #[test]
    #[ignore = "run by the_cap_in_the_environment_is_the_width_chosen, with KINANIM_SIMD set"]
    fn a_child_sees_its_cap() {
        let cap = std::env::var("KINANIM_SIMD_CHILD").ok().and_then(|v| Width::from_name(&v)).unwrap();
        assert_eq!(width(), detected().min(cap));
    }
}
