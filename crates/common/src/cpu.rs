//! Which build of a multiversioned kernel runs: the AVX2 one where the CPU has AVX2, unless the
//! calling thread asked for the portable builds ([`portable`], what tests comparing the two
//! use). Callers decide once on their own thread, before spreading the work over rayon's.

use std::cell::Cell;

thread_local! {
    static PORTABLE: Cell<bool> = const { Cell::new(false) };
}

/// Whether the AVX2 builds should run for work started on this thread.
pub fn avx2() -> bool {
    if PORTABLE.with(Cell::get) {
        return false;
    }
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Runs `f` with [`avx2`] false on this thread (the previous setting restored after).
pub fn portable<R>(f: impl FnOnce() -> R) -> R {
    let before = PORTABLE.with(|p| p.replace(true));
    let out = f();
    PORTABLE.with(|p| p.set(before));
    out
}

#[cfg(test)]
mod tests {
    use super::{avx2, portable};

    #[test]
    fn portable_turns_avx2_off_on_this_thread_only_and_restores_it() {
        let native = avx2();
        assert!(!portable(avx2));
        assert!(portable(|| std::thread::spawn(avx2).join().expect("thread")) == native);
        assert_eq!(avx2(), native);
    }
}
