//! Large arrays the traversal reads at random (the tree's nodes and leaf blocks, the
//! triangles' vertices and shading records) on 2 MiB pages where the system allows it.
//!
//! A ray's walk touches a few lines each in many pages of a tree of tens of megabytes; on
//! 4 KiB pages nearly every such touch also misses the TLB, and the page walk adds to the
//! wait for the line. Linux backs memory with transparent huge pages where it is told the
//! range may use them (`madvise(MADV_HUGEPAGE)`, needed where
//! `/sys/kernel/mm/transparent_hugepage/enabled` reads `madvise`, as on Debian by default);
//! Embree asks the same for its tree. The advice changes no value anywhere, only which pages
//! hold them; where the kernel refuses or has huge pages off, the arrays are ordinary ones.

/// Arrays smaller than this stay as they are (they fit in few pages anyway).
const MIN_BYTES: usize = 4 << 20;
const HUGE: usize = 2 << 20;

/// An empty `Vec` with room for `n` elements whose pages, as yet untouched, are advised
/// onto huge pages where the room spans whole 2 MiB-aligned ranges (the ragged ends stay on
/// small pages). Push into it without outgrowing `n`: a reallocation leaves the advice behind.
pub fn huge_vec<T>(n: usize) -> Vec<T> {
    let v: Vec<T> = Vec::with_capacity(n);
    advise(v.as_ptr().cast(), v.capacity().saturating_mul(std::mem::size_of::<T>()));
    v
}

/// `v.shrink_to_fit()` for a `Vec` too small for [`huge_vec`]'s advice; a larger one keeps
/// its room (a reallocation would move it off its huge pages; the room never touched takes
/// no memory).
pub fn shrink<T>(v: &mut Vec<T>) {
    if v.capacity().saturating_mul(std::mem::size_of::<T>()) < MIN_BYTES {
        v.shrink_to_fit();
    }
}

#[cfg(target_os = "linux")]
fn advise(start: *const u8, bytes: usize) {
    if bytes < MIN_BYTES {
        return;
    }
    let (lo, hi) = (start as usize, start as usize + bytes);
    let (a, b) = (lo.next_multiple_of(HUGE), hi / HUGE * HUGE);
    if a < b {
        // SAFETY: the range lies inside the Vec's own allocation (fresh from the allocator,
        // its contents not yet the Vec's); MADV_HUGEPAGE changes no contents, only which
        // pages back the range from now on (a failure leaves them as they are).
        unsafe {
            libc::madvise(a as *mut libc::c_void, b - a, libc::MADV_HUGEPAGE);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn advise(_start: *const u8, _bytes: usize) {}

#[cfg(test)]
mod tests {
    use super::*;

    /// The advice changes nothing a caller sees: the room asked for, filled in place without
    /// moving, the same values; a small `Vec` shrinks, a large one keeps its room.
    #[test]
    fn huge_vecs_hold_what_is_pushed_and_do_not_move() {
        for n in [0usize, 10, MIN_BYTES / 8 + 12_345] {
            let mut v: Vec<u64> = huge_vec(n);
            assert!(v.is_empty() && v.capacity() >= n);
            let at = v.as_ptr();
            v.extend((0..n as u64).map(|i| i.wrapping_mul(0x9E37_79B9_7F4A_7C15)));
            assert_eq!(v.as_ptr(), at, "moved while filled");
            assert!(v.iter().enumerate().all(|(i, &x)| x == (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)));
            v.truncate(n / 2);
            shrink(&mut v);
            if n * 8 < MIN_BYTES {
                assert_eq!(v.capacity(), v.len());
            } else {
                assert_eq!(v.as_ptr(), at, "a large Vec keeps its pages");
            }
        }
    }
}
