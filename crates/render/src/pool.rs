//! Recycles the large per-call buffers (splat records, tile lists, per-pixel state, gradient
//! slots) between renders. A fresh multi-MB allocation is a page fault per 4 KiB page on first
//! touch (the allocator hands freed memory back to the kernel), which cost several ms per call;
//! a recycled buffer is already mapped.

use std::mem::MaybeUninit;
use std::sync::Mutex;

/// Tile rectangles of the binning.
pub static RECTS: VecPool<[u32; 4]> = VecPool::new();
/// Sort keys, tile lists, per-pixel last indices.
pub static U32: VecPool<u32> = VecPool::new();
/// Per-pixel transmittance.
pub static F32: VecPool<f32> = VecPool::new();

/// Most buffers one pool keeps; a returned buffer beyond that drops the smallest kept one.
const MAX_KEPT: usize = 16;

/// A free list of vectors of `T`.
pub struct VecPool<T> {
    free: Mutex<Vec<Vec<T>>>,
}

impl<T: Copy> VecPool<T> {
    /// An empty pool.
    pub const fn new() -> Self {
        VecPool {
            free: Mutex::new(Vec::new()),
        }
    }

    /// An empty vector with capacity at least `cap`: the smallest kept one that fits, else the
    /// largest kept one grown (or a new one).
    pub fn take_empty(&self, cap: usize) -> Vec<T> {
        let mut v = self.pick(cap).unwrap_or_default();
        v.clear();
        v.reserve(cap);
        v
    }

    /// A vector of `len` uninitialised elements (see [`crate::uninit`]).
    pub fn take_uninit(&self, len: usize) -> Vec<MaybeUninit<T>> {
        let v = self.take_empty(len);
        let mut v = std::mem::ManuallyDrop::new(v);
        let (p, cap) = (v.as_mut_ptr(), v.capacity());
        // SAFETY: same allocation and capacity; `MaybeUninit<T>` has `T`'s layout and needs no
        // initialisation, and `len <= cap`.
        unsafe { Vec::from_raw_parts(p.cast::<MaybeUninit<T>>(), len, cap) }
    }

    /// A vector of `len` copies of `value`.
    pub fn take_filled(&self, len: usize, value: T) -> Vec<T> {
        let mut v = self.take_empty(len);
        v.resize(len, value);
        v
    }

    /// Hands `v` back for a later call (its contents are irrelevant).
    pub fn give(&self, v: Vec<T>) {
        if v.capacity() == 0 {
            return;
        }
        let Ok(mut free) = self.free.lock() else {
            return;
        };
        if free.len() >= MAX_KEPT {
            // Keep the larger buffers: drop the smallest (possibly `v` itself).
            let (i, small) = free
                .iter()
                .enumerate()
                .min_by_key(|(_, b)| b.capacity())
                .map(|(i, b)| (i, b.capacity()))
                .unwrap_or((0, 0));
            if small >= v.capacity() {
                return;
            }
            free.swap_remove(i);
        }
        free.push(v);
    }

    fn pick(&self, cap: usize) -> Option<Vec<T>> {
        let mut free = self.free.lock().ok()?;
        let fit = free
            .iter()
            .enumerate()
            .filter(|(_, b)| b.capacity() >= cap)
            .min_by_key(|(_, b)| b.capacity())
            .map(|(i, _)| i);
        let i = fit.or_else(|| {
            free.iter()
                .enumerate()
                .max_by_key(|(_, b)| b.capacity())
                .map(|(i, _)| i)
        })?;
        Some(free.swap_remove(i))
    }
}

impl<T: Copy> Default for VecPool<T> {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reuses_the_smallest_fitting_buffer() {
        let pool = VecPool::<u32>::new();
        pool.give(Vec::with_capacity(100));
        pool.give(Vec::with_capacity(10));
        let v = pool.take_empty(8);
        assert!(v.capacity() >= 8 && v.capacity() < 100);
        let w = pool.take_filled(50, 7);
        assert_eq!(w, vec![7; 50]);
        assert!(w.capacity() >= 100);
        assert_eq!(pool.take_uninit(3).len(), 3);
    }

    #[test]
    fn keeps_at_most_max_kept() {
        let pool = VecPool::<u8>::new();
        for i in 1..=40 {
            pool.give(Vec::with_capacity(i));
        }
        let free = pool.free.lock().unwrap();
        assert_eq!(free.len(), MAX_KEPT);
        assert!(free.iter().all(|b| b.capacity() > 40 - MAX_KEPT));
    }
}
