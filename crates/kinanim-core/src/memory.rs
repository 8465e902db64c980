//! Large buffers: backed by huge pages where the system offers them.
//!
//! A million-frame trial's series are tens of megabytes each; written for the first time they
//! cost a page fault every 4 KiB (a quarter of a million a gigabyte), which measured more than
//! half the time of decoding a C3D or of the angle pass. Advised to huge pages before they are
//! first written, they take one fault every 2 MB.

/// Asks the system to back `v`'s allocation with huge pages (2 MB on x86-64), before it is
/// first written. Only for allocations of 8 MB or more; a hint, silently refused where the
/// system does not take it.
pub fn advise_huge<T>(v: &Vec<T>) {
    #[cfg(target_os = "linux")]
    {
        let bytes = v.capacity() * std::mem::size_of::<T>();
        if bytes < 8 << 20 {
            return;
        }
        // SAFETY: sysconf reads a constant of the system.
        let page = usize::try_from(unsafe { libc::sysconf(libc::_SC_PAGESIZE) }).unwrap_or(0);
        if page == 0 || !page.is_power_of_two() {
            return;
        }
        // The whole pages inside the allocation.
        let start = (v.as_ptr() as usize).div_ceil(page) * page;
        let end = (v.as_ptr() as usize + bytes) / page * page;
        if end > start {
            // SAFETY: madvise(MADV_HUGEPAGE) only changes how the kernel backs these pages,
            // which lie inside `v`'s live allocation; it neither reads nor frees them.
            let _ = unsafe { libc::madvise(start as *mut libc::c_void, end - start, libc::MADV_HUGEPAGE) };
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

/// `n` zeroed items advised to huge pages before their first write (a large zeroed allocation
/// is the system's untouched pages: nothing is written twice).
pub fn zeroed<T: Clone + Default>(n: usize) -> Vec<T> {
    let v = vec![T::default(); n];
    advise_huge(&v);
    v
}

/// An empty vector with room for `n`, advised to huge pages ([`advise_huge`]).
pub fn with_capacity<T>(n: usize) -> Vec<T> {
    let v = Vec::with_capacity(n);
    advise_huge(&v);
    v
}
