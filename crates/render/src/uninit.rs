//! Output buffers that every element of is written exactly once by a parallel pass: allocating
//! them without zeroing saves a memset (and its page faults) of several MB per render.

use std::mem::MaybeUninit;

/// A vector of `len` uninitialised elements.
pub fn vec<T: Copy>(len: usize) -> Vec<MaybeUninit<T>> {
    let mut v = Vec::with_capacity(len);
    // SAFETY: `MaybeUninit` elements need no initialisation; the capacity is `len`.
    unsafe { v.set_len(len) };
    v
}

/// Converts a vector whose elements have all been written.
///
/// # Safety
/// Every element of `v` must have been initialised.
pub unsafe fn assume_init<T: Copy>(v: Vec<MaybeUninit<T>>) -> Vec<T> {
    let mut v = std::mem::ManuallyDrop::new(v);
    let (p, len, cap) = (v.as_mut_ptr(), v.len(), v.capacity());
    // SAFETY: same allocation, layout and length; `MaybeUninit<T>` has `T`'s layout and the
    // caller guarantees that all `len` elements are initialised.
    unsafe { Vec::from_raw_parts(p.cast::<T>(), len, cap) }
}
