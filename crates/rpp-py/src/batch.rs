//! Batch plumbing: read a numpy batch in place, fill one fresh output buffer from Rayon workers.
//!
//! Why this shape: a batch call used to copy the input into a `Vec`, again into per-item structs,
//! collect per-item rows and flatten them once more, with the output's pages first touched (and so
//! zeroed by the kernel) on the calling thread. Here the input is borrowed when it is C-contiguous,
//! each worker writes its own chunk of the single output buffer (page faults spread over the
//! threads), and the buffer becomes the numpy array without a copy.

use numpy::ndarray::ArrayViewD;
use rayon::prelude::*;
use std::borrow::Cow;
use std::mem::MaybeUninit;

/// The elements of an array in row-major order: borrowed when the array is C-contiguous (the usual
/// float64 numpy array), copied otherwise (a transposed or strided view).
pub fn row_major<'a>(a: &'a ArrayViewD<'_, f64>) -> Result<Cow<'a, [f64]>, OutOfMemory> {
    match a.as_slice() {
        Some(s) => Ok(Cow::Borrowed(s)),
        None => {
            let mut v = fresh(a.len())?;
            v.extend(a.iter().copied());
            Ok(Cow::Owned(v))
        }
    }
}

/// A fresh `Vec` of `n * width` items: each chunk of `chunk` rows is set to `init`, then handed
/// to `fill(first_row, rows)`. Chunks run on Rayon's pool when `n >= parallel_min`, else on the
/// calling thread. Row `r` of the result is the one `fill` saw for `r`, whatever the thread count.
pub fn par_rows<T, F>(
    n: usize,
    width: usize,
    chunk: usize,
    parallel_min: usize,
    init: T,
    fill: F,
) -> Result<Vec<T>, OutOfMemory>
where
    T: Copy + Send + Sync,
    F: Fn(usize, &mut [T]) + Sync + Send,
{
    let len = n.checked_mul(width).ok_or(OutOfMemory { bytes: usize::MAX })?;
    let step = chunk.max(1) * width.max(1);
    let mut buf: Vec<T> = fresh(len)?;
    advise_huge_pages(&mut buf);
    let run = |(c, part): (usize, &mut [MaybeUninit<T>])| fill(c * chunk.max(1), init_slice(part, init));
    let spare = &mut buf.spare_capacity_mut()[..len];
    if n >= parallel_min {
        in_process_pool(|| spare.par_chunks_mut(step).enumerate().for_each(run));
    } else {
        spare.chunks_mut(step).enumerate().for_each(run);
    }
    // SAFETY: the chunks cover `spare[..len]` and `run` initialised each of them (a panic in `fill`
    // unwinds past this line, dropping `buf` with length 0).
    unsafe { buf.set_len(len) };
    Ok(buf)
}

/// [`par_rows`] with two outputs of `widths.0` and `widths.1` items per row (e.g. IK solutions and
/// their counts), filled together by `fill(first_row, rows_a, rows_b)`.
pub fn par_rows2<T, U, F>(
    n: usize,
    widths: (usize, usize),
    chunk: usize,
    parallel_min: usize,
    init: (T, U),
    fill: F,
) -> Result<(Vec<T>, Vec<U>), OutOfMemory>
where
    T: Copy + Send + Sync,
    U: Copy + Send + Sync,
    F: Fn(usize, &mut [T], &mut [U]) + Sync + Send,
{
    let chunk = chunk.max(1);
    let (wa, wb) = (widths.0.max(1), widths.1.max(1));
    let too_big = OutOfMemory { bytes: usize::MAX };
    let (mut a, mut b): (Vec<T>, Vec<U>) =
        (fresh(n.checked_mul(wa).ok_or(too_big)?)?, fresh(n.checked_mul(wb).ok_or(too_big)?)?);
    advise_huge_pages(&mut a);
    advise_huge_pages(&mut b);
    let run = |(c, (pa, pb)): Chunk2<'_, T, U>| {
        let pa = init_slice(pa, init.0);
        let pb = init_slice(pb, init.1);
        fill(c * chunk, pa, pb);
    };
    let sa = &mut a.spare_capacity_mut()[..n * wa];
    let sb = &mut b.spare_capacity_mut()[..n * wb];
    // Both split into ceil(n / chunk) chunks of `chunk` rows (the last one shorter), so they pair up.
    if n >= parallel_min {
        in_process_pool(|| sa.par_chunks_mut(chunk * wa).zip(sb.par_chunks_mut(chunk * wb)).enumerate().for_each(run));
    } else {
        sa.chunks_mut(chunk * wa).zip(sb.chunks_mut(chunk * wb)).enumerate().for_each(run);
    }
    // SAFETY: the chunks cover both spare regions and `run` initialised each of them.
    unsafe {
        a.set_len(n * wa);
        b.set_len(n * wb);
    }
    Ok((a, b))
}

/// An output buffer could not be allocated: Python's `MemoryError` (as numpy raises), not an abort.
#[derive(Clone, Copy, Debug)]
pub struct OutOfMemory {
    /// Bytes asked for (`usize::MAX`: more than the address space).
    pub bytes: usize,
}

impl From<OutOfMemory> for pyo3::PyErr {
    fn from(e: OutOfMemory) -> Self {
        let what = if e.bytes == usize::MAX {
            "more than the address space".to_string()
        } else {
            format!("{} bytes", e.bytes)
        };
        pyo3::exceptions::PyMemoryError::new_err(format!("cannot allocate the batch output ({what})"))
    }
}

/// An empty `Vec` with room for `len` items, or [`OutOfMemory`] (never the allocator's abort).
fn fresh<T>(len: usize) -> Result<Vec<T>, OutOfMemory> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| OutOfMemory { bytes: len.saturating_mul(std::mem::size_of::<T>()) })?;
    Ok(v)
}

/// Runs `f` on the core's pool of this process (never Rayon's global pool, which a forked child
/// inherits without its threads); if that pool cannot start, on the calling thread.
fn in_process_pool(f: impl FnOnce() + Send) {
    let mut f = Some(f);
    let ran = rpp_core::planner::with_threads(None, || {
        (f.take().expect("runs once"))();
        Ok(())
    });
    if ran.is_err() {
        if let Some(f) = f {
            f();
        }
    }
}

/// Chunk index and the two output chunks of [`par_rows2`].
type Chunk2<'a, T, U> = (usize, (&'a mut [MaybeUninit<T>], &'a mut [MaybeUninit<U>]));

/// Sets every element of `part` to `init` and returns it as initialised.
fn init_slice<T: Copy>(part: &mut [MaybeUninit<T>], init: T) -> &mut [T] {
    for v in part.iter_mut() {
        v.write(init);
    }
    // SAFETY: every element was initialised just above, and `MaybeUninit<T>` has the layout of `T`.
    unsafe { &mut *(part as *mut [MaybeUninit<T>] as *mut [T]) }
}

/// Outputs at least this large (bytes) ask for transparent huge pages.
const HUGE_MIN_BYTES: usize = 8 << 20;

/// Asks Linux to back a large fresh buffer with 2 MiB pages. Such a buffer is a fresh `mmap`
/// (beyond glibc's mmap threshold), so its first write faults in and zeroes every 4 KiB page; under
/// a hypervisor those faults cost about as much as the IK that fills the page (measured: 15-20% of
/// `ik_batch` on 200 000 poses). With `transparent_hugepage=madvise` (the usual default) this is the
/// only way to get huge pages. A hint: if the kernel declines, nothing changes.
fn advise_huge_pages<T>(v: &mut Vec<T>) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        const MADV_HUGEPAGE: i32 = 14;
        extern "C" {
            fn madvise(addr: *mut std::ffi::c_void, len: usize, advice: i32) -> i32;
        }
        let bytes = v.capacity() * std::mem::size_of::<T>();
        if bytes < HUGE_MIN_BYTES {
            return;
        }
        let start = v.as_mut_ptr() as usize;
        let first = start.next_multiple_of(PAGE);
        let end = (start + bytes) / PAGE * PAGE;
        if end > first {
            // SAFETY: [first, end) lies inside the Vec's own allocation, and MADV_HUGEPAGE changes
            // neither the contents nor the validity of the mapping. The result is ignored (a hint).
            unsafe {
                madvise(first as *mut std::ffi::c_void, end - first, MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}
