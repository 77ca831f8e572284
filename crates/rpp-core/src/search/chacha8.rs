//! The training RNG of Dyna-Q: exactly the stream of `rand_chacha::ChaCha8Rng` with the same
//! seed, word for word, generated 16 blocks at a time by an AVX-512 or AVX2 kernel where the CPU
//! has one.
//!
//! Planning draws a word per simulated update, so generating the words was about a quarter of a
//! training run with `rand_chacha`'s 4-block core. The kernels here compute 16 (AVX-512) or 8
//! (AVX2) blocks at once in the "vertical" layout (one register per state word, one block per
//! lane), which needs no shuffles between the rounds; only the output is transposed. AVX-512
//! also rotates in one instruction, where AVX2 needs a byte shuffle or two shifts and an or; on
//! the bench machine that took the words' share of a run from 7 ms to 4 ms. Where neither is
//! available, `rand_chacha`'s own core generates the same words.
//!
//! The buffer is open to the search module through [`ChaCha8Rng::with_words`], so a planning
//! batch reads its words where they were generated instead of copying them out.

use rand::rand_core::block::BlockRngCore;
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Core;

/// Words in one ChaCha block.
const BLOCK_WORDS: usize = 16;
/// Blocks per refill: one per 32-bit lane of an AVX-512 register (two AVX2 calls, four of the
/// fallback).
const BLOCKS: usize = 16;
/// Words in [`ChaCha8Rng`]'s buffer.
const WORDS: usize = BLOCK_WORDS * BLOCKS;

/// Which generator fills the buffer. Chosen once per RNG, so one stream never mixes kernels (they
/// agree anyway, which the tests check).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kernel {
    /// `rand_chacha`'s core (4 blocks a call).
    Core,
    /// [`avx2::blocks8`].
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// [`avx512::blocks16`].
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Kernel {
    /// The fastest kernel this CPU runs.
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Kernel::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return Kernel::Avx2;
            }
        }
        Kernel::Core
    }

    /// Every kernel this CPU runs (for the tests, which compare them).
    #[cfg(test)]
    fn available() -> Vec<Self> {
        let mut k = vec![Kernel::Core];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                k.push(Kernel::Avx2);
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                k.push(Kernel::Avx512);
            }
        }
        k
    }
}

/// The words of one refill, aligned to a cache line so that the kernel's stores and the planning
/// batch's loads do not split lines.
#[repr(C, align(64))]
struct Buffer([u32; WORDS]);

#[cfg(target_arch = "x86_64")]
impl Buffer {
    /// The first and the second half, for the 8-block AVX2 kernel.
    fn halves(&mut self) -> (&mut [u32; avx2::WORDS], &mut [u32; avx2::WORDS]) {
        const { assert!(2 * avx2::WORDS == WORDS) };
        let (a, b) = self.0.split_at_mut(avx2::WORDS);
        match (a.try_into(), b.try_into()) {
            (Ok(a), Ok(b)) => (a, b),
            _ => unreachable!("two halves of {WORDS} words are {} words each", avx2::WORDS),
        }
    }
}

/// `rand_chacha::ChaCha8Rng`'s stream with `rand_core::block::BlockRng`'s rules for consuming
/// it. Those rules read the word stream contiguously whatever the buffer's length (a `next_u64`
/// at the last word takes the next refill's first word as its high half), so a buffer of 16
/// blocks instead of their 4 yields the same draws.
pub(super) struct ChaCha8Rng {
    /// The key, as the state's words 4..12 (for the SIMD kernels).
    key: [u32; 8],
    /// The counter of the next block to generate (for the SIMD kernels).
    block: u64,
    /// The same state for the fallback kernel, which keeps its own counter.
    core: ChaCha8Core,
    kernel: Kernel,
    buf: Buffer,
    /// The next unread word of `buf`; `WORDS` when they are all read.
    index: usize,
}

impl ChaCha8Rng {
    /// The stream of `rand_chacha::ChaCha8Rng::seed_from_u64(seed)`.
    pub(super) fn seed_from_u64(seed: u64) -> Self {
        Self::with_kernel(seed, Kernel::detect())
    }

    /// [`ChaCha8Rng::seed_from_u64`] with a given kernel (the tests compare the two).
    fn with_kernel(seed: u64, kernel: Kernel) -> Self {
        // The key as `rand_chacha` derives it from the seed (rand_core's PCG32 expansion): asked
        // of `rand_chacha` itself rather than derived again here, so the two cannot drift apart.
        let seed_bytes = rand_chacha::ChaCha8Rng::seed_from_u64(seed).get_seed();
        let key = std::array::from_fn(|i| {
            let b = &seed_bytes[4 * i..4 * i + 4];
            u32::from_le_bytes([b[0], b[1], b[2], b[3]])
        });
        ChaCha8Rng {
            key,
            block: 0,
            core: ChaCha8Core::from_seed(seed_bytes),
            kernel,
            buf: Buffer([0; WORDS]),
            index: WORDS,
        }
    }

    /// Fills the buffer with the next 16 blocks and sets the read position to `index`.
    #[inline]
    fn generate_and_set(&mut self, index: usize) {
        match self.kernel {
            Kernel::Core => refill_core(&mut self.core, &mut self.buf.0),
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                let (first, second) = self.buf.halves();
                let later = self.block.wrapping_add((BLOCKS / 2) as u64);
                // SAFETY: `Kernel::Avx2` is only chosen where the CPU has AVX2
                // (`Kernel::detect`, `Kernel::available`).
                unsafe {
                    avx2::blocks8(&self.key, self.block, first);
                    avx2::blocks8(&self.key, later, second);
                }
            }
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => {
                // SAFETY: `Kernel::Avx512` is only chosen where the CPU has AVX-512F
                // (`Kernel::detect`, `Kernel::available`).
                unsafe { avx512::blocks16(&self.key, self.block, &mut self.buf.0) };
            }
        }
        self.block = self.block.wrapping_add(BLOCKS as u64);
        self.index = index;
    }

    /// Calls `f` on the next `len` words of the stream, in order, as one or more slices of the
    /// buffer (a new slice after each refill), and consumes them: the words `Rng::fill` on a
    /// `[u32; len]` would give on a little-endian machine, without copying them out. `f` must not
    /// draw from this RNG (it cannot: the RNG is borrowed); draws after the call come after the
    /// `len` words.
    #[inline]
    pub(super) fn with_words(&mut self, mut len: usize, mut f: impl FnMut(&[u32])) {
        while len > 0 {
            if self.index >= WORDS {
                self.generate_and_set(0);
            }
            let k = (WORDS - self.index).min(len);
            f(&self.buf.0[self.index..self.index + k]);
            self.index += k;
            len -= k;
        }
    }

    /// `dest.len()` words, in stream order ([`ChaCha8Rng::with_words`] into a slice).
    #[cfg(test)]
    fn fill_words(&mut self, dest: &mut [u32]) {
        let mut done = 0;
        self.with_words(dest.len(), |w| {
            dest[done..done + w.len()].copy_from_slice(w);
            done += w.len();
        });
    }
}

/// `rand_core::block::BlockRng`'s `RngCore`, rule for rule.
impl RngCore for ChaCha8Rng {
    #[inline]
    fn next_u32(&mut self) -> u32 {
        if self.index >= WORDS {
            self.generate_and_set(0);
        }
        let value = self.buf.0[self.index];
        self.index += 1;
        value
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        let read_u64 = |buf: &[u32; WORDS], i: usize| (u64::from(buf[i + 1]) << 32) | u64::from(buf[i]);
        let index = self.index;
        if index < WORDS - 1 {
            self.index += 2;
            read_u64(&self.buf.0, index)
        } else if index >= WORDS {
            self.generate_and_set(2);
            read_u64(&self.buf.0, 0)
        } else {
            // The last word is the low half; the next refill's first word the high half.
            let x = u64::from(self.buf.0[WORDS - 1]);
            self.generate_and_set(1);
            let y = u64::from(self.buf.0[0]);
            (y << 32) | x
        }
    }

    fn fill_bytes(&mut self, dest: &mut [u8]) {
        // Word by word, little-endian, a partial last word consumed whole (`fill_via_chunks`).
        for chunk in dest.chunks_mut(4) {
            let w = self.next_u32().to_le_bytes();
            chunk.copy_from_slice(&w[..chunk.len()]);
        }
    }
}

/// The fallback refill: calls of `rand_chacha`'s core, 4 blocks each, in counter order.
fn refill_core(core: &mut ChaCha8Core, out: &mut [u32; WORDS]) {
    let mut results = <ChaCha8Core as BlockRngCore>::Results::default();
    for quarter in out.chunks_exact_mut(WORDS / 4) {
        core.generate(&mut results);
        quarter.copy_from_slice(results.as_ref());
    }
}

/// The state's words 0..4, "expand 32-byte k".
#[cfg(target_arch = "x86_64")]
const SIGMA: [u32; 4] = [0x6170_7865, 0x3320_646e, 0x7962_2d32, 0x6b20_6574];

/// The 64-bit counters of blocks `counter .. counter + N`, split into their low and high words
/// (the state's words 12 and 13), one per lane.
#[cfg(target_arch = "x86_64")]
fn counter_lanes<const N: usize>(counter: u64) -> ([i32; N], [i32; N]) {
    let lane = |j: usize| counter.wrapping_add(j as u64);
    (std::array::from_fn(|j| lane(j) as u32 as i32), std::array::from_fn(|j| (lane(j) >> 32) as u32 as i32))
}

/// The AVX2 kernel: ChaCha with 8 rounds on 8 consecutive blocks, one per lane.
///
/// Its functions are `unsafe` because they need AVX2, which the caller must make sure the CPU has
/// (the crate's other AVX2 code is written the same way).
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{counter_lanes, BLOCK_WORDS, SIGMA};
    use std::arch::x86_64::*;

    /// Words of the 8 blocks of one call.
    pub(super) const WORDS: usize = 8 * BLOCK_WORDS;

    /// The byte shuffles that rotate each 32-bit word left by 16 and by 8 bits: one shuffle
    /// instead of two shifts and an or.
    #[derive(Clone, Copy)]
    struct Rotations {
        by16: __m256i,
        by8: __m256i,
    }

    /// [`Rotations`]: destination byte `i` of each word takes source byte `(i - r / 8) mod 4`.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn rotations() -> Rotations {
        let by16 = _mm256_setr_epi8(
            2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13, //
            2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13,
        );
        let by8 = _mm256_setr_epi8(
            3, 0, 1, 2, 7, 4, 5, 6, 11, 8, 9, 10, 15, 12, 13, 14, //
            3, 0, 1, 2, 7, 4, 5, 6, 11, 8, 9, 10, 15, 12, 13, 14,
        );
        Rotations { by16, by8 }
    }

    /// Each word rotated left by `L` bits (`R = 32 - L`).
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn rotl<const L: i32, const R: i32>(x: __m256i) -> __m256i {
        _mm256_or_si256(_mm256_slli_epi32::<L>(x), _mm256_srli_epi32::<R>(x))
    }

    /// The ChaCha quarter round on four state words of 8 blocks.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn quarter(
        r: Rotations,
        (mut a, mut b, mut c, mut d): (__m256i, __m256i, __m256i, __m256i),
    ) -> (__m256i, __m256i, __m256i, __m256i) {
        a = _mm256_add_epi32(a, b);
        d = _mm256_shuffle_epi8(_mm256_xor_si256(d, a), r.by16);
        c = _mm256_add_epi32(c, d);
        b = rotl::<12, 20>(_mm256_xor_si256(b, c));
        a = _mm256_add_epi32(a, b);
        d = _mm256_shuffle_epi8(_mm256_xor_si256(d, a), r.by8);
        c = _mm256_add_epi32(c, d);
        b = rotl::<7, 25>(_mm256_xor_si256(b, c));
        (a, b, c, d)
    }

    /// A column round and a diagonal round.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn double_round(r: Rotations, x: &mut [__m256i; 16]) {
        (x[0], x[4], x[8], x[12]) = quarter(r, (x[0], x[4], x[8], x[12]));
        (x[1], x[5], x[9], x[13]) = quarter(r, (x[1], x[5], x[9], x[13]));
        (x[2], x[6], x[10], x[14]) = quarter(r, (x[2], x[6], x[10], x[14]));
        (x[3], x[7], x[11], x[15]) = quarter(r, (x[3], x[7], x[11], x[15]));
        (x[0], x[5], x[10], x[15]) = quarter(r, (x[0], x[5], x[10], x[15]));
        (x[1], x[6], x[11], x[12]) = quarter(r, (x[1], x[6], x[11], x[12]));
        (x[2], x[7], x[8], x[13]) = quarter(r, (x[2], x[7], x[8], x[13]));
        (x[3], x[4], x[9], x[14]) = quarter(r, (x[3], x[4], x[9], x[14]));
    }

    /// The input state of blocks `counter .. counter + 8`, one per lane: the constants, the
    /// key, the 64-bit block counter (low word 12, high word 13, carried per lane) and stream 0
    /// (words 14, 15), as `rand_chacha` lays it out.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn input(key: &[u32; 8], counter: u64) -> [__m256i; 16] {
        let (lo, hi) = counter_lanes::<8>(counter);
        let mut x = [_mm256_setzero_si256(); 16];
        for (v, &w) in x.iter_mut().zip(SIGMA.iter().chain(key)) {
            *v = _mm256_set1_epi32(w as i32);
        }
        x[12] = _mm256_setr_epi32(lo[0], lo[1], lo[2], lo[3], lo[4], lo[5], lo[6], lo[7]);
        x[13] = _mm256_setr_epi32(hi[0], hi[1], hi[2], hi[3], hi[4], hi[5], hi[6], hi[7]);
        // Words 14 and 15: stream 0.
        x
    }

    /// Writes the state words `first .. first + 8` of 8 blocks (`x[i]` is word `i`, lane `j`
    /// block `j`) to `out` block after block: an 8x8 transpose of 32-bit words.
    #[inline]
    #[target_feature(enable = "avx2")]
    unsafe fn store_transposed(x: &[__m256i; 16], first: usize, out: &mut [u32; WORDS]) {
        let [r0, r1, r2, r3, r4, r5, r6, r7] = [0, 1, 2, 3, 4, 5, 6, 7].map(|i| x[first + i]);
        // Pairs of words: t0 = (r0 r1 of lanes 0, 1 | 4, 5), t1 = (lanes 2, 3 | 6, 7), ...
        let (t0, t1) = (_mm256_unpacklo_epi32(r0, r1), _mm256_unpackhi_epi32(r0, r1));
        let (t2, t3) = (_mm256_unpacklo_epi32(r2, r3), _mm256_unpackhi_epi32(r2, r3));
        let (t4, t5) = (_mm256_unpacklo_epi32(r4, r5), _mm256_unpackhi_epi32(r4, r5));
        let (t6, t7) = (_mm256_unpacklo_epi32(r6, r7), _mm256_unpackhi_epi32(r6, r7));
        // Quadruples: u0 = (r0..r4 of lane 0 | lane 4), u1 = (lane 1 | 5), u2 = (2 | 6), u3 = (3 | 7).
        let (u0, u1) = (_mm256_unpacklo_epi64(t0, t2), _mm256_unpackhi_epi64(t0, t2));
        let (u2, u3) = (_mm256_unpacklo_epi64(t1, t3), _mm256_unpackhi_epi64(t1, t3));
        let (u4, u5) = (_mm256_unpacklo_epi64(t4, t6), _mm256_unpackhi_epi64(t4, t6));
        let (u6, u7) = (_mm256_unpacklo_epi64(t5, t7), _mm256_unpackhi_epi64(t5, t7));
        let blocks = [
            _mm256_permute2x128_si256::<0x20>(u0, u4),
            _mm256_permute2x128_si256::<0x20>(u1, u5),
            _mm256_permute2x128_si256::<0x20>(u2, u6),
            _mm256_permute2x128_si256::<0x20>(u3, u7),
            _mm256_permute2x128_si256::<0x31>(u0, u4),
            _mm256_permute2x128_si256::<0x31>(u1, u5),
            _mm256_permute2x128_si256::<0x31>(u2, u6),
            _mm256_permute2x128_si256::<0x31>(u3, u7),
        ];
        for (j, v) in blocks.into_iter().enumerate() {
            let dst = &mut out[j * BLOCK_WORDS + first..j * BLOCK_WORDS + first + 8];
            // SAFETY: `dst` is 8 writable `u32`s (the slice is bounds-checked), the 32 bytes an
            // unaligned store writes.
            unsafe { _mm256_storeu_si256(dst.as_mut_ptr().cast(), v) };
        }
    }

    /// Blocks `counter .. counter + 8` of the key's stream 0, with 8 rounds, block after block
    /// into `out`: what two calls of `rand_chacha::ChaCha8Core::generate` give at that counter.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn blocks8(key: &[u32; 8], counter: u64, out: &mut [u32; WORDS]) {
        let r = rotations();
        let start = input(key, counter);
        let mut x = start;
        for _ in 0..4 {
            double_round(r, &mut x);
        }
        for (w, s) in x.iter_mut().zip(start) {
            *w = _mm256_add_epi32(*w, s);
        }
        store_transposed(&x, 0, out);
        store_transposed(&x, 8, out);
    }
}

/// The AVX-512 kernel: ChaCha with 8 rounds on 16 consecutive blocks, one per lane.
///
/// (Its intrinsics and target feature are stable since Rust 1.89, the crate's minimum.)
#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{counter_lanes, BLOCK_WORDS, SIGMA, WORDS};
    use std::arch::x86_64::*;

    /// The ChaCha quarter round on four state words of 16 blocks.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn quarter(
        (mut a, mut b, mut c, mut d): (__m512i, __m512i, __m512i, __m512i),
    ) -> (__m512i, __m512i, __m512i, __m512i) {
        a = _mm512_add_epi32(a, b);
        d = _mm512_rol_epi32::<16>(_mm512_xor_si512(d, a));
        c = _mm512_add_epi32(c, d);
        b = _mm512_rol_epi32::<12>(_mm512_xor_si512(b, c));
        a = _mm512_add_epi32(a, b);
        d = _mm512_rol_epi32::<8>(_mm512_xor_si512(d, a));
        c = _mm512_add_epi32(c, d);
        b = _mm512_rol_epi32::<7>(_mm512_xor_si512(b, c));
        (a, b, c, d)
    }

    /// A column round and a diagonal round.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn double_round(x: &mut [__m512i; 16]) {
        (x[0], x[4], x[8], x[12]) = quarter((x[0], x[4], x[8], x[12]));
        (x[1], x[5], x[9], x[13]) = quarter((x[1], x[5], x[9], x[13]));
        (x[2], x[6], x[10], x[14]) = quarter((x[2], x[6], x[10], x[14]));
        (x[3], x[7], x[11], x[15]) = quarter((x[3], x[7], x[11], x[15]));
        (x[0], x[5], x[10], x[15]) = quarter((x[0], x[5], x[10], x[15]));
        (x[1], x[6], x[11], x[12]) = quarter((x[1], x[6], x[11], x[12]));
        (x[2], x[7], x[8], x[13]) = quarter((x[2], x[7], x[8], x[13]));
        (x[3], x[4], x[9], x[14]) = quarter((x[3], x[4], x[9], x[14]));
    }

    /// 16 words as the lanes of a register, lane `j` = `w[j]`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn lanes(w: &[i32; 16]) -> __m512i {
        // SAFETY: `w` is 16 readable `i32`s, the 64 bytes an unaligned load reads.
        unsafe { _mm512_loadu_si512(w.as_ptr().cast()) }
    }

    /// The input state of blocks `counter .. counter + 16`, one per lane, laid out as in
    /// `avx2::input`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn input(key: &[u32; 8], counter: u64) -> [__m512i; 16] {
        let (lo, hi) = counter_lanes::<16>(counter);
        let mut x = [_mm512_setzero_si512(); 16];
        for (v, &w) in x.iter_mut().zip(SIGMA.iter().chain(key)) {
            *v = _mm512_set1_epi32(w as i32);
        }
        x[12] = lanes(&lo);
        x[13] = lanes(&hi);
        // Words 14 and 15: stream 0.
        x
    }

    /// The 4x4 transposes of 32-bit words within each 128-bit lane: of rows `a, b, c, d`
    /// (words `4g .. 4g + 4`, lane `j` block `j`), output `k` holds in its 128-bit lane `l` those
    /// four words of block `4 l + k`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn transpose_in_lanes([a, b, c, d]: [__m512i; 4]) -> [__m512i; 4] {
        let (t0, t1) = (_mm512_unpacklo_epi32(a, b), _mm512_unpackhi_epi32(a, b));
        let (t2, t3) = (_mm512_unpacklo_epi32(c, d), _mm512_unpackhi_epi32(c, d));
        [
            _mm512_unpacklo_epi64(t0, t2),
            _mm512_unpackhi_epi64(t0, t2),
            _mm512_unpacklo_epi64(t1, t3),
            _mm512_unpackhi_epi64(t1, t3),
        ]
    }

    /// The 4x4 transpose of 128-bit lanes: output `l` is lane `l` of each of `v`, in order.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn transpose_lanes([v0, v1, v2, v3]: [__m512i; 4]) -> [__m512i; 4] {
        // 0x88 takes lanes 0 and 2 of each operand, 0xdd lanes 1 and 3.
        let (t0, t1) = (_mm512_shuffle_i32x4::<0x88>(v0, v1), _mm512_shuffle_i32x4::<0xdd>(v0, v1));
        let (t2, t3) = (_mm512_shuffle_i32x4::<0x88>(v2, v3), _mm512_shuffle_i32x4::<0xdd>(v2, v3));
        [
            _mm512_shuffle_i32x4::<0x88>(t0, t2),
            _mm512_shuffle_i32x4::<0x88>(t1, t3),
            _mm512_shuffle_i32x4::<0xdd>(t0, t2),
            _mm512_shuffle_i32x4::<0xdd>(t1, t3),
        ]
    }

    /// Writes the 16 state words of 16 blocks (`x[i]` is word `i`, lane `j` block `j`) to `out`
    /// block after block: a 16x16 transpose of 32-bit words.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn store_transposed(x: &[__m512i; 16], out: &mut [u32; WORDS]) {
        let v: [[__m512i; 4]; 4] =
            std::array::from_fn(|g| transpose_in_lanes([x[4 * g], x[4 * g + 1], x[4 * g + 2], x[4 * g + 3]]));
        let (blocks, _) = out.as_chunks_mut::<BLOCK_WORDS>();
        for k in 0..4 {
            let rows = transpose_lanes([v[0][k], v[1][k], v[2][k], v[3][k]]);
            for (l, row) in rows.into_iter().enumerate() {
                let dst = &mut blocks[4 * l + k];
                // SAFETY: `dst` is 16 writable `u32`s, the 64 bytes an unaligned store writes.
                unsafe { _mm512_storeu_si512(dst.as_mut_ptr().cast(), row) };
            }
        }
    }

    /// Blocks `counter .. counter + 16` of the key's stream 0, with 8 rounds, block after block
    /// into `out`: what four calls of `rand_chacha::ChaCha8Core::generate` give at that counter.
    #[target_feature(enable = "avx512f")]
    pub(super) fn blocks16(key: &[u32; 8], counter: u64, out: &mut [u32; WORDS]) {
        let start = input(key, counter);
        let mut x = start;
        for _ in 0..4 {
            double_round(&mut x);
        }
        for (w, s) in x.iter_mut().zip(start) {
            *w = _mm512_add_epi32(*w, s);
        }
        store_transposed(&x, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::{any, prop_assert_eq, proptest, ProptestConfig};
    use rand::Rng;

    /// One draw of each kind, by `op`, from both generators: they must agree.
    fn same_draw(op: u32, n: usize, ours: &mut ChaCha8Rng, theirs: &mut rand_chacha::ChaCha8Rng) {
        match op {
            0 => assert_eq!(ours.next_u32(), theirs.next_u32()),
            1 => assert_eq!(ours.next_u64(), theirs.next_u64()),
            2 => {
                let (mut a, mut b) = (vec![0u32; n], vec![0u32; n]);
                ours.fill_words(&mut a);
                theirs.fill(&mut b[..]);
                assert_eq!(a, b);
            }
            3 => {
                let (mut a, mut b) = (vec![0u8; n % 70], vec![0u8; n % 70]);
                ours.fill_bytes(&mut a);
                theirs.fill_bytes(&mut b);
                assert_eq!(a, b);
            }
            4 => assert_eq!(ours.random::<f64>().to_bits(), theirs.random::<f64>().to_bits()),
            5 => {
                let mut v = Vec::with_capacity(n);
                ours.with_words(n, |w| v.extend_from_slice(w));
                let mut b = vec![0u32; n];
                theirs.fill(&mut b[..]);
                assert_eq!(v, b);
            }
            _ => {
                let m = n % 40 + 1;
                assert_eq!(ours.random_range(0..m), theirs.random_range(0..m));
            }
        }
    }

    /// `ops` mixed draws from `kernel`'s stream against `rand_chacha`'s.
    fn check_mixed(seed: u64, kernel: Kernel, ops: usize) {
        let mut ours = ChaCha8Rng::with_kernel(seed, kernel);
        let mut theirs = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut op = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9);
        for _ in 0..ops {
            let (o, n) = (op.random_range(0..7), op.random_range(0..300));
            same_draw(o, n, &mut ours, &mut theirs);
        }
    }

    /// The kernels this CPU can run.
    fn kernels() -> Vec<Kernel> {
        Kernel::available()
    }

    /// The training RNG must be `ChaCha8Rng`'s stream draw for draw, whatever the mix of calls
    /// (batches that straddle a refill, `next_u64` across one, partial byte fills).
    #[test]
    fn rng_is_the_chacha8rng_stream() {
        for kernel in kernels() {
            for seed in [0u64, 1, 2, 42, u64::MAX] {
                check_mixed(seed, kernel, 20_000);
            }
        }
    }

    /// `next_u64` at every offset of the buffer, so one of them takes the last word of a refill
    /// and the first of the next; and `next_u32` and whole-buffer reads around it.
    #[test]
    fn next_u64_across_every_refill_offset() {
        for kernel in kernels() {
            for skip in 0..2 * WORDS + 3 {
                let mut ours = ChaCha8Rng::with_kernel(7, kernel);
                let mut theirs = rand_chacha::ChaCha8Rng::seed_from_u64(7);
                for _ in 0..skip {
                    assert_eq!(ours.next_u32(), theirs.next_u32());
                }
                for _ in 0..3 * WORDS / 2 {
                    assert_eq!(ours.next_u64(), theirs.next_u64());
                }
                assert_eq!(ours.next_u32(), theirs.next_u32());
            }
        }
    }

    /// Each SIMD kernel gives the fallback's words refill after refill.
    #[test]
    fn simd_kernels_are_the_core_kernel() {
        for kernel in kernels().into_iter().skip(1) {
            for seed in [0u64, 3, 1 << 40, u64::MAX] {
                let mut a = ChaCha8Rng::with_kernel(seed, kernel);
                let mut b = ChaCha8Rng::with_kernel(seed, Kernel::Core);
                for _ in 0..64 {
                    a.generate_and_set(0);
                    b.generate_and_set(0);
                    assert_eq!(a.buf.0, b.buf.0, "{kernel:?}");
                }
            }
        }
    }

    /// The SIMD kernels' counter carry into word 13 and their wrap at 2^64 (inside one call and
    /// between calls), against `rand_chacha` positioned at the same block.
    #[test]
    fn simd_kernels_carry_the_block_counter() {
        for kernel in kernels().into_iter().skip(1) {
            for start in [(1u64 << 32) - 3, (1u64 << 32) - 8, u64::MAX - 4, u64::MAX - 15, u64::MAX] {
                let mut ours = ChaCha8Rng::with_kernel(5, kernel);
                ours.block = start;
                let mut theirs = rand_chacha::ChaCha8Rng::seed_from_u64(5);
                theirs.set_word_pos(u128::from(start) * BLOCK_WORDS as u128);
                for _ in 0..3 {
                    let mut want = [0u32; WORDS];
                    theirs.fill(&mut want[..]);
                    ours.generate_and_set(0);
                    assert_eq!(ours.buf.0, want, "{kernel:?}, blocks from {start}");
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// Any seed, any mix of draws: `rand_chacha`'s stream.
        #[test]
        fn any_seed_is_the_chacha8rng_stream(seed in any::<u64>(), ops in proptest::collection::vec((0u32..7, 0usize..300), 1..60)) {
            for kernel in kernels() {
                let mut ours = ChaCha8Rng::with_kernel(seed, kernel);
                let mut theirs = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                for &(o, n) in &ops {
                    same_draw(o, n, &mut ours, &mut theirs);
                }
                // And the next few thousand words, through several refills.
                let mut a = vec![0u32; 4 * WORDS + 5];
                let mut b = a.clone();
                ours.fill_words(&mut a);
                theirs.fill(&mut b[..]);
                prop_assert_eq!(a, b);
            }
        }
    }
}
