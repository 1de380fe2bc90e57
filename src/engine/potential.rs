//! The long-range potential: the screened Poisson (Helmholtz) equation of
//! HEDAC (heat-equation-driven area coverage; Ivić, Crnković and Mezić
//! 2017), solved on a coarse grid over the area.
//!
//! `alpha * laplacian(u) - beta * u = -s` with zero flux across the area's
//! edges. The source `s` is a map's per-cell value (what it has not yet
//! explained); the solution is `s` smoothed by a kernel of length
//! `sqrt(alpha / beta)` and total weight `1 / beta`, so with `beta = 1`
//! the potential reads as a local weighted mean of the source in the
//! source's own units. Following its gradient leads a vehicle towards the
//! nearest large unexplained mass, however far: the gradient never
//! vanishes where any source is left.
//!
//! **Discretisation.** The fine grid's cells are averaged into square
//! blocks of `factor` cells a side (the last row and column of blocks may
//! be partial: their mean is over the cells they hold). On the block grid
//! the five-point Laplacian with mirrored (zero-flux) edges is diagonalised
//! by the orthonormal cosine transform DCT-II along each axis: mode
//! `(kx, ky)` has eigenvalue `-(lambda_x(kx) + lambda_y(ky))` with
//! `lambda(k) = (4 / h^2) sin^2(pi k / 2N)`. The solve transforms the
//! source, divides each mode by `beta + alpha (lambda_x + lambda_y)` and
//! transforms back: exact for the discrete equation, no iteration, no
//! warm start needed. Each axis's transforms are FFTs of its length
//! (`rustfft`'s scalar planner, two real rows a complex FFT, the same bits
//! on every CPU),
//! `O(nx ny log(nx ny))` a solve: the dense products with cosine tables
//! they replaced were `O(nx ny (nx + ny))`, 7.8 million multiply-adds a
//! solve for the 125 x 125 blocks of a 4 km square at 32 m, most of a
//! hundred-vehicle guided run.
//!
//! **Outlined areas** ([`Potential::with_area`]). A block is open when it
//! holds a searched cell; zero flux holds across every face between an
//! open and a closed block too, so the potential flows around a hole (a
//! lake, a town) and never across it, and does not leak out of a concave
//! boundary. The operator `beta u - alpha laplacian(u)` on the open
//! blocks (the five-point Laplacian with only open neighbours) is no
//! longer diagonalised by the cosine transform: it is solved by conjugate
//! gradients preconditioned by one multigrid V-cycle. The operator is
//! symmetric positive definite and its condition number is at most
//! `1 + 8 alpha / (beta h^2)` (the screening keeps it bounded whatever
//! the area's size: 177 with HEDAC's defaults, 75 m over 16 m blocks);
//! with the diagonal alone for a preconditioner that took about `sqrt`
//! of it times `ln(1 / tolerance) / 2` iterations (107 a solve on
//! lake-search). The V-cycle's levels have blocks of twice the side, a
//! block open when it holds an open one and a face between two only
//! where their open blocks share one; a damped Jacobi sweep before and
//! after, the residual restricted as a quarter of the open children's
//! sum and the correction handed back to each of them, and eight sweeps
//! on the coarsest level, where `alpha / h^2 <= beta / 4` or a side is
//! under four blocks. It is symmetric and positive definite (tested), and
//! takes the iterations to 11 a solve on lake-search, each about five
//! times the work of one before. It stops at a relative residual of
//! [`RELATIVE_RESIDUAL`], and starts from the vehicle's previous potential
//! ([`Potential::solve_from`]: its source changed only where the map has
//! looked since). Closed blocks hold 0, as does a part of the area that a
//! wall cuts off and that holds no source (the coarse levels join what a
//! wall parts, so the iteration would leave it a residue of the
//! tolerance's order). A rectangle without an outline takes the cosine
//! path unchanged, bit for bit. On lake-search (225 x 162 blocks of 20 m)
//! the guided MPC's hour took 25.7-30.5 s with the diagonal and takes
//! 13.2-14.7 s (three interleaved runs each, 2026-12-21); HEDAC's, 28-43
//! s and 27-30 s (most of its time is elsewhere).
//!
//! **Reading it.** [`Field::at`] interpolates bilinearly between block
//! centres (clamped at the edges), so the potential is continuous across
//! the fine cells a plan visits; on an outlined area the weights are
//! those of the open blocks among the four, renormalised (a closed block's
//! 0 would otherwise pull the potential down towards a hole's edge, a
//! gradient the zero-flux solution does not have).

use std::f64::consts::PI;
use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlannerScalar};

use super::grid::Grid;

/// Parameters of one potential.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PotentialParams {
    /// Diffusion `alpha`, m^2.
    pub alpha: f64,
    /// Screening `beta`, dimensionless.
    pub beta: f64,
    /// Side of a block of the potential's grid, metres (rounded to a
    /// whole number of cells, at least one).
    pub cell: f64,
    /// Seconds between re-solves of one vehicle's potential.
    pub every: f64,
}

/// A solver for one grid: the cosine tables and the modes' divisors.
#[derive(Clone, Debug)]
pub struct Potential {
    /// Fine cells per block side.
    factor: usize,
    fine_nx: usize,
    fine_ny: usize,
    nx: usize,
    ny: usize,
    /// Block side, metres.
    h: f64,
    /// Cosine transforms along a row (`nx` points) and a column (`ny`).
    cos_x: Cosine,
    cos_y: Cosine,
    /// `1 / (beta + alpha (lambda_x + lambda_y))` by mode, row-major,
    /// times the transforms' scale `4 / (nx ny)`.
    inverse: Vec<f64>,
    /// An outlined area's open blocks and their operator (`None`: every
    /// block is open).
    mask: Option<Mask>,
    pub params: PotentialParams,
}

/// The open blocks of an outlined area and the masked operator's parts.
#[derive(Clone, Debug)]
struct Mask {
    /// The operator on the blocks (its `open`: per block, whether it
    /// holds a searched cell), then the multigrid preconditioner's
    /// coarser levels, each of blocks twice the side of the one before.
    levels: Vec<Level>,
    /// Per open block, the connected part of the area it lies in (open
    /// blocks joined by faces), and how many parts there are.
    part: Vec<u32>,
    parts: usize,
}

/// Labels the connected parts of the open blocks of `level` (faces join
/// them); closed blocks get `u32::MAX`. Returns the labels and their count.
fn label_parts(level: &Level) -> (Vec<u32>, usize) {
    let mut part = vec![u32::MAX; level.open.len()];
    let mut parts = 0;
    let mut stack = Vec::new();
    for start in 0..part.len() {
        if !level.open[start] || part[start] != u32::MAX {
            continue;
        }
        part[start] = parts as u32;
        stack.push(start);
        while let Some(i) = stack.pop() {
            let f = level.faces[i];
            let near = [
                (f & 1 != 0).then(|| i - 1),
                (f & 2 != 0).then(|| i + 1),
                (f & 4 != 0).then(|| i - level.nx),
                (f & 8 != 0).then(|| i + level.nx),
            ];
            for j in near.into_iter().flatten() {
                if part[j] == u32::MAX {
                    part[j] = parts as u32;
                    stack.push(j);
                }
            }
        }
        parts += 1;
    }
    (part, parts)
}

/// One level of the multigrid preconditioner: the masked operator on
/// blocks of some side, a block open when it holds an open block of the
/// level below.
#[derive(Clone, Debug)]
struct Level {
    nx: usize,
    ny: usize,
    /// `alpha / h^2` at this level's side.
    k: f64,
    /// Shared with the fields solved on the finest level.
    open: Arc<Vec<bool>>,
    /// Per block, its open neighbours: bit 0 west, 1 east, 2 south, 3
    /// north (none for a closed block).
    faces: Vec<u8>,
    /// Per block, the operator's diagonal `beta + k faces` (`beta + 4 k`
    /// on a closed block, which is decoupled).
    diagonal: Vec<f64>,
    /// Per block, a Jacobi sweep's [`SMOOTHING`] over the diagonal (0 on
    /// a closed block, which stays 0).
    relax: Vec<f64>,
}

/// The damping of the preconditioner's Jacobi sweeps (4/5, the best
/// smoother of its kind for the five-point Laplacian).
const SMOOTHING: f64 = 0.8;

/// Jacobi sweeps on the coarsest level, where the screening dominates the
/// Laplacian (`alpha / h^2 <= beta / 4`: the level's condition number is
/// at most 3) or the grid is down to a few blocks.
const COARSEST_SWEEPS: usize = 8;

impl Level {
    /// The level of blocks `open` with a face wherever two open blocks
    /// meet.
    fn new(open: Vec<bool>, nx: usize, ny: usize, beta: f64, k: f64) -> Level {
        let mut faces = vec![0u8; nx * ny];
        for y in 0..ny {
            for x in 0..nx {
                let i = y * nx + x;
                if open[i] {
                    faces[i] = (x > 0 && open[i - 1]) as u8
                        | ((x + 1 < nx && open[i + 1]) as u8) << 1
                        | ((y > 0 && open[i - nx]) as u8) << 2
                        | ((y + 1 < ny && open[i + nx]) as u8) << 3;
                }
            }
        }
        Level::with_faces(open, faces, nx, ny, beta, k)
    }

    fn with_faces(
        open: Vec<bool>,
        faces: Vec<u8>,
        nx: usize,
        ny: usize,
        beta: f64,
        k: f64,
    ) -> Level {
        let diagonal = faces
            .iter()
            .zip(&open)
            .map(|(f, &o)| beta + k * if o { f.count_ones() } else { 4 } as f64)
            .collect::<Vec<f64>>();
        let relax = diagonal
            .iter()
            .zip(&open)
            .map(|(d, &o)| if o { SMOOTHING / d } else { 0.0 })
            .collect();
        Level {
            nx,
            ny,
            k,
            open: Arc::new(open),
            faces,
            diagonal,
            relax,
        }
    }

    /// The level of blocks twice the side, or `None` when this one is
    /// the coarsest ([`COARSEST_SWEEPS`]). A coarse block is open when it
    /// holds an open block, and two coarse blocks share a face only where
    /// two open blocks of theirs do: what a wall parts here stays parted
    /// there, and a potential with no source beyond a wall stays 0.
    fn coarser(&self, beta: f64) -> Option<Level> {
        if self.k <= beta / 4.0 || self.nx < 4 || self.ny < 4 {
            return None;
        }
        let (nx, ny) = (self.nx.div_ceil(2), self.ny.div_ceil(2));
        let mut open = vec![false; nx * ny];
        let mut faces = vec![0u8; nx * ny];
        for (i, c) in self.open_children(nx) {
            let f = self.faces[i];
            open[c] = true;
            // East and north faces that cross into another coarse block;
            // the west and south ones are the same faces seen from there.
            if f & 2 != 0 && self.parent(i + 1, nx) != c {
                faces[c] |= 2;
                faces[c + 1] |= 1;
            }
            if f & 8 != 0 && self.parent(i + self.nx, nx) != c {
                faces[c] |= 8;
                faces[c + nx] |= 4;
            }
        }
        Some(Level::with_faces(open, faces, nx, ny, beta, self.k / 4.0))
    }

    /// The block of the coarser level (`nx` wide) that holds block `i`.
    fn parent(&self, i: usize, nx: usize) -> usize {
        (i / self.nx / 2) * nx + (i % self.nx) / 2
    }

    /// Every open block with the block of the coarser level (`nx` wide)
    /// that holds it, in order, without a division per block.
    fn open_children(&self, nx: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        (0..self.ny).flat_map(move |y| {
            (0..self.nx)
                .map(move |x| (y * self.nx + x, (y / 2) * nx + x / 2))
                .filter(|&(i, _)| self.open[i])
        })
    }

    /// `out = A u` (a closed block's row is its diagonal alone); returns
    /// `u . A u`.
    fn apply(&self, u: &[f64], out: &mut [f64]) -> f64 {
        let nx = self.nx;
        let mut uau = 0.0;
        for (i, ((o, &f), &d)) in out
            .iter_mut()
            .zip(&self.faces)
            .zip(&self.diagonal)
            .enumerate()
        {
            let mut near = 0.0;
            if f & 1 != 0 {
                near += u[i - 1];
            }
            if f & 2 != 0 {
                near += u[i + 1];
            }
            if f & 4 != 0 {
                near += u[i - nx];
            }
            if f & 8 != 0 {
                near += u[i + nx];
            }
            *o = d * u[i] - self.k * near;
            uau += u[i] * *o;
        }
        uau
    }

    /// One damped Jacobi sweep on `A z = r`, in place (`scratch` holds `A
    /// z`); closed blocks stay 0.
    fn sweep(&self, r: &[f64], z: &mut [f64], scratch: &mut [f64]) {
        self.apply(z, scratch);
        for (((z, r), a), w) in z.iter_mut().zip(r).zip(&*scratch).zip(&self.relax) {
            *z += w * (r - a);
        }
    }
}

/// `z = M r` for the V-cycle `M` over `levels` (finest first; `work` their
/// buffers, [`Work::for_levels`]): a Jacobi
/// sweep from zero, the residual averaged onto the coarser level (a
/// quarter of its open children's sum), solved there likewise, added back
/// to the open children, and a Jacobi sweep. Pre- and post-sweeps are the
/// same symmetric sweep and restriction is a multiple of the
/// prolongation's transpose, so `M` is symmetric; damped at 4/5 below the
/// sweeps' limit of 1, it is positive definite: a preconditioner for
/// conjugate gradients.
fn v_cycle(levels: &[Level], work: &mut [Work], r: &[f64], z: &mut [f64]) {
    let (l, (w, below)) = (&levels[0], work.split_first_mut().expect("a level's work"));
    for ((z, r), w) in z.iter_mut().zip(r).zip(&l.relax) {
        *z = w * r;
    }
    let Some(coarse) = levels.get(1) else {
        for _ in 1..COARSEST_SWEEPS {
            l.sweep(r, z, &mut w.scratch);
        }
        return;
    };
    l.apply(z, &mut w.scratch);
    w.rc.fill(0.0);
    for (i, c) in l.open_children(coarse.nx) {
        w.rc[c] += 0.25 * (r[i] - w.scratch[i]);
    }
    v_cycle(&levels[1..], below, &w.rc, &mut w.zc);
    for (i, c) in l.open_children(coarse.nx) {
        z[i] += w.zc[c];
    }
    l.sweep(r, z, &mut w.scratch);
}

/// One level's buffers for [`v_cycle`], made once a solve: `A z` on the
/// level, and the residual and correction on the level below it (empty
/// on the coarsest).
struct Work {
    scratch: Vec<f64>,
    rc: Vec<f64>,
    zc: Vec<f64>,
}

impl Work {
    fn for_levels(levels: &[Level]) -> Vec<Work> {
        (0..levels.len())
            .map(|k| {
                let below = levels.get(k + 1).map_or(0, |c| c.nx * c.ny);
                Work {
                    scratch: vec![0.0; levels[k].nx * levels[k].ny],
                    rc: vec![0.0; below],
                    zc: vec![0.0; below],
                }
            })
            .collect()
    }
}

/// Where conjugate gradients stop on an outlined area: the residual's
/// norm relative to the source's.
pub const RELATIVE_RESIDUAL: f64 = 1e-8;

/// A solved potential, per block, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    nx: usize,
    ny: usize,
    h: f64,
    values: Vec<f64>,
    /// The open blocks of an outlined area (`None`: all).
    open: Option<Arc<Vec<bool>>>,
    /// Largest value (0 for an empty source).
    pub max: f64,
    /// Conjugate-gradient iterations of the solve (0 on the cosine path).
    pub iterations: u32,
}

/// The unnormalised cosine transforms of one length `n`, two real rows at
/// a time by one complex FFT of that length: DCT-II `X_k = sum_i x_i
/// cos(pi k (i + 1/2) / n)` and DCT-III `x_i = X_0 / 2 + sum_{k >= 1} X_k
/// cos(pi k (i + 1/2) / n)`, so DCT-III after DCT-II is `n / 2` times the
/// identity.
///
/// Each transform is Makhoul's: DCT-II reorders the row (even entries,
/// then the odd ones reversed), takes its FFT `V` and keeps `Re(V_k
/// w_k)`, `w_k = e^(-i pi k / 2n)`; DCT-III builds the Hermitian sequence
/// `(X_k + i X_(n-k)) w_k / 2` (`X_0 / 2` first), whose FFT is real and is
/// the row reordered. A row is real, so one complex FFT carries two:
/// DCT-II transforms `a + i b` and separates the halves by the FFT's
/// symmetry (`V_a = (Z_k + conj Z_(n-k)) / 2`, `V_b = (Z_k - conj
/// Z_(n-k)) / 2i`); DCT-III's two Hermitian sequences give a real and an
/// imaginary part. Half the FFTs of one row at a time.
///
/// The FFT is `rustfft`'s scalar planner's, chosen by the length alone:
/// the same arithmetic, so the same bits, on every CPU (its default
/// planner picks AVX or SSE code by what the CPU has, which would make
/// runs differ between machines).
#[derive(Clone)]
struct Cosine {
    fft: Arc<dyn Fft<f64>>,
    /// `w_k / 2`, `w_k = e^(-i pi k / 2n)`: both transforms halve
    /// (exactly, a power of two).
    half_twiddles: Vec<Complex<f64>>,
    /// The row's entry at each place of the reordered sequence: the even
    /// entries in order, then the odd ones reversed.
    order: Vec<usize>,
}

/// The buffers of [`Cosine`]'s transforms, reused across rows.
#[derive(Default)]
struct CosineWork {
    buffer: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl Cosine {
    fn new(n: usize) -> Cosine {
        let fft = FftPlannerScalar::<f64>::new().plan_fft_forward(n);
        let half_twiddles = (0..n)
            .map(|k| Complex::from_polar(1.0, -PI * k as f64 / (2 * n) as f64) * 0.5)
            .collect();
        let order = (0..n).step_by(2).chain((1..n).step_by(2).rev()).collect();
        Cosine {
            fft,
            half_twiddles,
            order,
        }
    }

    fn len(&self) -> usize {
        self.order.len()
    }

    fn prepare(&self, work: &mut CosineWork) {
        let n = self.len();
        work.buffer.resize(n, Complex::default());
        work.scratch
            .resize(self.fft.get_inplace_scratch_len(), Complex::default());
    }

    /// DCT-II of `a` and of `b` (a row of zeros when absent), in place.
    fn dct2(&self, a: &mut [f64], b: Option<&mut [f64]>, work: &mut CosineWork) {
        let n = self.len();
        self.prepare(work);
        match &b {
            Some(b) => {
                for (z, &i) in work.buffer.iter_mut().zip(&self.order) {
                    *z = Complex::new(a[i], b[i]);
                }
            }
            None => {
                for (z, &i) in work.buffer.iter_mut().zip(&self.order) {
                    *z = Complex::new(a[i], 0.0);
                }
            }
        }
        self.fft
            .process_with_scratch(&mut work.buffer, &mut work.scratch);
        // `Z_0` and its mirror are one entry (`w_0 = 1`): `Re` and `Im`.
        let (z, w) = (&work.buffer, &self.half_twiddles);
        a[0] = z[0].re;
        for k in 1..n {
            a[k] = ((z[k] + z[n - k].conj()) * w[k]).re;
        }
        if let Some(b) = b {
            b[0] = z[0].im;
            for k in 1..n {
                b[k] = ((z[k] - z[n - k].conj()) * w[k]).im;
            }
        }
    }

    /// DCT-III of `a` and of `b` (a row of zeros when absent), in place.
    fn dct3(&self, a: &mut [f64], b: Option<&mut [f64]>, work: &mut CosineWork) {
        let n = self.len();
        self.prepare(work);
        let w = &self.half_twiddles;
        let z = &mut work.buffer;
        // `a`'s Hermitian sequence plus `i` times `b`'s.
        match &b {
            Some(b) => {
                z[0] = Complex::new(0.5 * a[0], 0.5 * b[0]);
                for k in 1..n {
                    let ha = Complex::new(a[k], a[n - k]) * w[k];
                    let hb = Complex::new(b[k], b[n - k]) * w[k];
                    z[k] = Complex::new(ha.re - hb.im, ha.im + hb.re);
                }
            }
            None => {
                z[0] = Complex::new(0.5 * a[0], 0.0);
                for k in 1..n {
                    z[k] = Complex::new(a[k], a[n - k]) * w[k];
                }
            }
        }
        self.fft
            .process_with_scratch(&mut work.buffer, &mut work.scratch);
        for (z, &i) in work.buffer.iter().zip(&self.order) {
            a[i] = z.re;
        }
        if let Some(b) = b {
            for (z, &i) in work.buffer.iter().zip(&self.order) {
                b[i] = z.im;
            }
        }
    }
}

impl std::fmt::Debug for Cosine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Cosine({})", self.len())
    }
}

/// `f` on the rows of `data` (rows of `n`) two at a time, with the row's
/// index; an odd last row alone.
fn row_pairs(data: &mut [f64], n: usize, mut f: impl FnMut(usize, &mut [f64], Option<&mut [f64]>)) {
    let mut pairs = data.chunks_exact_mut(2 * n);
    let mut row = 0;
    for pair in &mut pairs {
        let (a, b) = pair.split_at_mut(n);
        f(row, a, Some(b));
        row += 2;
    }
    let rest = pairs.into_remainder();
    if !rest.is_empty() {
        f(row, rest, None);
    }
}

/// `a` (`rows` rows of `cols`) transposed into `t`.
fn transpose(a: &[f64], rows: usize, cols: usize, t: &mut [f64]) {
    for (r, row) in a.chunks_exact(cols).enumerate() {
        for (c, &v) in row.iter().enumerate() {
            t[c * rows + r] = v;
        }
    }
}

/// The orthonormal DCT-II matrix of size `n`: `C[k][i] = s_k cos(pi k (i +
/// 1/2) / n)`, `s_0 = sqrt(1/n)`, else `sqrt(2/n)`. Its transpose is its
/// inverse. (The tests' dense reference for the fast transforms.)
#[cfg(test)]
fn dct_matrix(n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for k in 0..n {
        let s = if k == 0 {
            (1.0 / n as f64).sqrt()
        } else {
            (2.0 / n as f64).sqrt()
        };
        for i in 0..n {
            c[k * n + i] = s * (PI * k as f64 * (i as f64 + 0.5) / n as f64).cos();
        }
    }
    c
}

/// Eigenvalue of minus the 1-D Laplacian with mirrored edges, mode `k` of
/// `n`, spacing `h`.
fn lambda(k: usize, n: usize, h: f64) -> f64 {
    let s = (PI * k as f64 / (2.0 * n as f64)).sin();
    4.0 * s * s / (h * h)
}

impl Potential {
    pub fn new(grid: &Grid, params: PotentialParams) -> Potential {
        let factor = ((params.cell / grid.cell).round() as usize).max(1);
        let (fine_nx, fine_ny) = (grid.nx as usize, grid.ny as usize);
        let nx = fine_nx.div_ceil(factor);
        let ny = fine_ny.div_ceil(factor);
        let h = factor as f64 * grid.cell;
        let lx: Vec<f64> = (0..nx).map(|k| lambda(k, nx, h)).collect();
        let ly: Vec<f64> = (0..ny).map(|k| lambda(k, ny, h)).collect();
        // The orthonormal transform's scale `s_k` forward and back is
        // `s_k^2 = 2 / n` for every mode once DCT-III's halved `X_0` is
        // counted: `4 / (nx ny)` over both axes, folded in here.
        let scale = 4.0 / (nx * ny) as f64;
        let mut inverse = Vec::with_capacity(nx * ny);
        for &y in &ly {
            for &x in &lx {
                inverse.push(scale / (params.beta + params.alpha * (x + y)));
            }
        }
        Potential {
            factor,
            fine_nx,
            fine_ny,
            nx,
            ny,
            h,
            cos_x: Cosine::new(nx),
            cos_y: Cosine::new(ny),
            inverse,
            mask: None,
            params,
        }
    }

    /// The potential of an outlined area: `searched(cell)` for each fine
    /// cell; a block is open when it holds a searched cell. Zero flux
    /// across the faces of closed blocks (the module's doc).
    pub fn with_area(mut self, searched: impl Fn(usize) -> bool) -> Potential {
        let f = self.factor;
        let mut open = vec![false; self.nx * self.ny];
        for cy in 0..self.fine_ny {
            for cx in 0..self.fine_nx {
                if searched(cy * self.fine_nx + cx) {
                    open[(cy / f) * self.nx + cx / f] = true;
                }
            }
        }
        if open.iter().all(|&o| o) {
            self.mask = None;
            return self;
        }
        let k = self.params.alpha / (self.h * self.h);
        let mut levels = vec![Level::new(open, self.nx, self.ny, self.params.beta, k)];
        while let Some(next) = levels.last().and_then(|l| l.coarser(self.params.beta)) {
            levels.push(next);
        }
        let (part, parts) = label_parts(&levels[0]);
        self.mask = Some(Mask {
            levels,
            part,
            parts,
        });
        self
    }

    /// The block grid's size `(nx, ny)` and block side in metres.
    pub fn shape(&self) -> (usize, usize, f64) {
        (self.nx, self.ny, self.h)
    }

    /// Block means of a per-cell map given by `value(cell index)` (the
    /// objective's `(1 - zeta) p`, row-major: the undetected probability).
    pub fn coarsen(&self, value: impl Fn(usize) -> f64) -> Vec<f64> {
        (0..self.nx * self.ny)
            .map(|b| self.block_mean(b, &value))
            .collect()
    }

    /// [`Potential::coarsen`] brought up to date: `means`, the block means
    /// of the same map earlier, computed again in the blocks holding a cell
    /// set in `changed` (one bit a cell, as [`Belief::take_changed`] gives
    /// them). Bit for bit the whole map's coarsening, as a block's mean is
    /// computed the same way either way; the work is the changed blocks'.
    ///
    /// [`Belief::take_changed`]: super::belief::Belief::take_changed
    pub fn recoarsen(&self, value: impl Fn(usize) -> f64, changed: &[u64], means: &mut [f64]) {
        assert_eq!(means.len(), self.nx * self.ny, "means per block");
        let mut dirty = vec![false; means.len()];
        for (w, &bits) in changed.iter().enumerate() {
            if bits != 0 {
                self.mark_blocks(w * 64, bits, &mut dirty);
            }
        }
        for (b, m) in means.iter_mut().enumerate() {
            if dirty[b] {
                *m = self.block_mean(b, &value);
            }
        }
    }

    /// Marks in `dirty` the blocks holding a cell whose bit is set in
    /// `bits`, the 64 cells from `first` on. The word is cut where it
    /// crosses a block's side or a row's end, and a piece with a bit set
    /// marks its block: a few divisions a word, not two a set bit.
    fn mark_blocks(&self, first: usize, bits: u64, dirty: &mut [bool]) {
        let f = self.factor;
        let (mut cx, mut cy) = (first % self.fine_nx, first / self.fine_nx);
        let mut at = 0;
        while at < 64 && cy < self.fine_ny {
            let side = ((cx / f + 1) * f).min(self.fine_nx);
            let n = (side - cx).min(64 - at);
            let piece = (bits >> at) & (u64::MAX >> (64 - n));
            if piece != 0 {
                dirty[(cy / f) * self.nx + cx / f] = true;
            }
            at += n;
            cx += n;
            if cx == self.fine_nx {
                (cx, cy) = (0, cy + 1);
            }
        }
    }

    /// The mean of `value` over block `b`'s cells: row by row, each row's
    /// cells summed in order (the last row and column of blocks may hold
    /// fewer than `factor` a side).
    fn block_mean(&self, b: usize, value: &impl Fn(usize) -> f64) -> f64 {
        let f = self.factor;
        let (bx, by) = (b % self.nx, b / self.nx);
        let (x0, x1) = (bx * f, ((bx + 1) * f).min(self.fine_nx));
        let (y0, y1) = (by * f, ((by + 1) * f).min(self.fine_ny));
        let mut sum = 0.0;
        for cy in y0..y1 {
            let row = cy * self.fine_nx;
            sum += (row + x0..row + x1).map(value).sum::<f64>();
        }
        sum / ((y1 - y0) as f64 * (x1 - x0) as f64)
    }

    /// Solves for a source given per block (row-major, `nx * ny`).
    pub fn solve(&self, source: &[f64]) -> Field {
        self.solve_from(source, None)
    }

    /// As [`Potential::solve`], an outlined area's iteration starting from
    /// `previous` (the last potential of the same map: its source changed
    /// only where the map has looked since). The cosine path ignores it.
    pub fn solve_from(&self, source: &[f64], previous: Option<&Field>) -> Field {
        assert_eq!(source.len(), self.nx * self.ny, "source per block");
        if let Some(mask) = &self.mask {
            let start = previous.filter(|f| f.values.len() == source.len());
            return self.solve_open(source, mask, start.map(|f| f.values.as_slice()));
        }
        // Forward along the rows, then along the columns (a transposed
        // copy, so each column is contiguous), where each mode is divided
        // and transformed back; then back along the rows.
        let (nx, ny) = (self.nx, self.ny);
        let mut work = CosineWork::default();
        let mut rows = source.to_vec();
        row_pairs(&mut rows, nx, |_, a, b| self.cos_x.dct2(a, b, &mut work));
        let mut columns = vec![0.0; rows.len()];
        transpose(&rows, ny, nx, &mut columns);
        // Column `kx`'s modes divided by their `beta + alpha lambda`.
        let divide = |column: &mut [f64], kx: usize| {
            for (ky, m) in column.iter_mut().enumerate() {
                *m *= self.inverse[ky * nx + kx];
            }
        };
        row_pairs(&mut columns, ny, |kx, a, mut b| {
            self.cos_y.dct2(a, b.as_deref_mut(), &mut work);
            divide(a, kx);
            if let Some(b) = b.as_deref_mut() {
                divide(b, kx + 1);
            }
            self.cos_y.dct3(a, b, &mut work);
        });
        let mut values = rows;
        transpose(&columns, nx, ny, &mut values);
        row_pairs(&mut values, nx, |_, a, b| self.cos_x.dct3(a, b, &mut work));
        let max = values.iter().copied().fold(0.0, f64::max);
        Field {
            nx: self.nx,
            ny: self.ny,
            h: self.h,
            values,
            open: None,
            max,
            iterations: 0,
        }
    }

    /// `out = A u`, `A = beta - alpha laplacian` on the open blocks, the
    /// Laplacian over open neighbours only (zero flux elsewhere); a closed
    /// block's row is its diagonal alone. Returns `u . A u`.
    fn apply_open(&self, u: &[f64], mask: &Mask, out: &mut [f64]) -> f64 {
        mask.levels[0].apply(u, out)
    }

    /// Conjugate gradients preconditioned by a multigrid V-cycle on the
    /// open blocks (the module's doc), from `start` or zero.
    fn solve_open(&self, source: &[f64], mask: &Mask, start: Option<&[f64]>) -> Field {
        let n = source.len();
        let open = &mask.levels[0].open;
        let b: Vec<f64> = source
            .iter()
            .zip(open.iter())
            .map(|(&s, &o)| if o { s } else { 0.0 })
            .collect();
        let mut u = start.map_or_else(|| vec![0.0; n], <[f64]>::to_vec);
        let mut r = b.clone();
        let mut ap = vec![0.0; n];
        if start.is_some() {
            self.apply_open(&u, mask, &mut ap);
            for (r, a) in r.iter_mut().zip(&ap) {
                *r -= a;
            }
        }
        let levels = &mask.levels[..];
        let mut work = Work::for_levels(levels);
        let mut z = vec![0.0; n];
        v_cycle(levels, &mut work, &r, &mut z);
        let mut p = z.clone();
        let mut rz: f64 = r.iter().zip(&z).map(|(r, z)| r * z).sum();
        let mut rr: f64 = r.iter().map(|r| r * r).sum();
        let goal = (RELATIVE_RESIDUAL * RELATIVE_RESIDUAL) * b.iter().map(|b| b * b).sum::<f64>();
        let mut iterations = 0;
        // The condition number bounds the iterations; the cap only guards
        // against a parameter set far outside the stated ranges.
        while rr > goal && iterations < 10_000 {
            let pap = self.apply_open(&p, mask, &mut ap);
            let step = rz / pap;
            let mut sq = 0.0;
            for k in 0..n {
                u[k] += step * p[k];
                r[k] -= step * ap[k];
                sq += r[k] * r[k];
            }
            v_cycle(levels, &mut work, &r, &mut z);
            let next: f64 = r.iter().zip(&z).map(|(r, z)| r * z).sum();
            let keep = next / rz;
            (rz, rr) = (next, sq);
            for (p, z) in p.iter_mut().zip(&z) {
                *p = z + keep * *p;
            }
            iterations += 1;
        }
        // A part of the area with no source holds exactly 0 (the coarse
        // levels join what a wall parts, so the iteration leaves it some
        // residue of the tolerance's order), as does every closed block.
        let mut sourced = vec![false; mask.parts];
        for (&p, &b) in mask.part.iter().zip(&b) {
            if p != u32::MAX && b != 0.0 {
                sourced[p as usize] = true;
            }
        }
        for (v, &p) in u.iter_mut().zip(&mask.part) {
            if p == u32::MAX || !sourced[p as usize] {
                *v = 0.0;
            }
        }
        let max = u.iter().copied().fold(0.0, f64::max);
        Field {
            nx: self.nx,
            ny: self.ny,
            h: self.h,
            values: u,
            open: Some(open.clone()),
            max,
            iterations,
        }
    }
}

impl Field {
    /// The potential at a point, metres: bilinear between block centres.
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let fx = (x / self.h - 0.5).clamp(0.0, (self.nx - 1) as f64);
        let fy = (y / self.h - 0.5).clamp(0.0, (self.ny - 1) as f64);
        let (x0, y0) = (fx.floor() as usize, fy.floor() as usize);
        let (x1, y1) = ((x0 + 1).min(self.nx - 1), (y0 + 1).min(self.ny - 1));
        let (tx, ty) = (fx - x0 as f64, fy - y0 as f64);
        let v = |x: usize, y: usize| self.values[y * self.nx + x];
        let Some(open) = &self.open else {
            let bottom = v(x0, y0) * (1.0 - tx) + v(x1, y0) * tx;
            let top = v(x0, y1) * (1.0 - tx) + v(x1, y1) * tx;
            return bottom * (1.0 - ty) + top * ty;
        };
        let (mut sum, mut weight) = (0.0, 0.0);
        for (x, y, w) in [
            (x0, y0, (1.0 - tx) * (1.0 - ty)),
            (x1, y0, tx * (1.0 - ty)),
            (x0, y1, (1.0 - tx) * ty),
            (x1, y1, tx * ty),
        ] {
            if open[y * self.nx + x] {
                sum += w * v(x, y);
                weight += w;
            }
        }
        if weight > 0.0 { sum / weight } else { 0.0 }
    }

    /// The gradient at a point by central differences of [`Field::at`]
    /// over one block, per metre.
    pub fn gradient(&self, x: f64, y: f64) -> (f64, f64) {
        let d = self.h / 2.0;
        (
            (self.at(x + d, y) - self.at(x - d, y)) / (2.0 * d),
            (self.at(x, y + d) - self.at(x, y - d)) / (2.0 * d),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(alpha: f64, beta: f64, cell: f64) -> PotentialParams {
        PotentialParams {
            alpha,
            beta,
            cell,
            every: 1.0,
        }
    }

    /// The solve by dense orthonormal cosine matrices: `U = C_y^T (C_y S
    /// C_x^T / (beta + alpha (lambda_x + lambda_y))) C_x`.
    fn dense_solve(
        source: &[f64],
        nx: usize,
        ny: usize,
        h: f64,
        alpha: f64,
        beta: f64,
    ) -> Vec<f64> {
        let (cx, cy) = (dct_matrix(nx), dct_matrix(ny));
        let mut modes = vec![0.0; nx * ny];
        for ky in 0..ny {
            for kx in 0..nx {
                let mut m = 0.0;
                for y in 0..ny {
                    for x in 0..nx {
                        m += cy[ky * ny + y] * cx[kx * nx + x] * source[y * nx + x];
                    }
                }
                modes[ky * nx + kx] = m / (beta + alpha * (lambda(kx, nx, h) + lambda(ky, ny, h)));
            }
        }
        let mut u = vec![0.0; nx * ny];
        for y in 0..ny {
            for x in 0..nx {
                for ky in 0..ny {
                    for kx in 0..nx {
                        u[y * nx + x] += cy[ky * ny + y] * cx[kx * nx + x] * modes[ky * nx + kx];
                    }
                }
            }
        }
        u
    }

    #[test]
    fn the_cosine_transforms_two_rows_at_a_time_are_their_definitions() {
        // Lengths 1 to 12 (odd, even, prime): each row of a pair and a
        // row alone against the sums that define DCT-II and DCT-III.
        for n in 1..=12 {
            let cos = |k: usize, i: usize| (PI * k as f64 * (i as f64 + 0.5) / n as f64).cos();
            let dct2 = |x: &[f64]| -> Vec<f64> {
                (0..n)
                    .map(|k| (0..n).map(|i| x[i] * cos(k, i)).sum())
                    .collect()
            };
            let dct3 = |x: &[f64]| -> Vec<f64> {
                (0..n)
                    .map(|i| x[0] / 2.0 + (1..n).map(|k| x[k] * cos(k, i)).sum::<f64>())
                    .collect()
            };
            let a: Vec<f64> = (0..n).map(|i| ((i * 37 + 3) % 11) as f64 - 4.5).collect();
            let b: Vec<f64> = (0..n).map(|i| ((i * 53 + 1) % 7) as f64 * 0.3).collect();
            let close = |got: &[f64], want: &[f64], what: &str| {
                for (k, (g, w)) in got.iter().zip(want).enumerate() {
                    assert!((g - w).abs() < 1e-12, "n {n} {what} {k}: {g} {w}");
                }
            };
            let c = Cosine::new(n);
            let mut work = CosineWork::default();
            type Transform = fn(&Cosine, &mut [f64], Option<&mut [f64]>, &mut CosineWork);
            type Definition<'d> = &'d dyn Fn(&[f64]) -> Vec<f64>;
            let kinds: [(&str, Transform, Definition); 2] =
                [("dct2", Cosine::dct2, &dct2), ("dct3", Cosine::dct3, &dct3)];
            for (what, fast, slow) in kinds {
                let (mut pa, mut pb, mut alone) = (a.clone(), b.clone(), b.clone());
                fast(&c, &mut pa, Some(&mut pb), &mut work);
                fast(&c, &mut alone, None, &mut work);
                close(&pa, &slow(&a), what);
                close(&pb, &slow(&b), what);
                close(&alone, &slow(&b), what);
            }
        }
    }

    #[test]
    fn the_fast_transforms_solve_as_the_dense_matrices_do() {
        // Prime, odd, even and one-block sides (the FFT's lengths take
        // different factorisations), an irregular source.
        for (nx, ny) in [(13, 3), (12, 5), (1, 4), (7, 1), (16, 9)] {
            let h = 10.0;
            let grid = Grid::new(nx as f64 * h, ny as f64 * h, h);
            let p = Potential::new(&grid, params(900.0, 0.7, h));
            assert_eq!((p.nx, p.ny), (nx, ny));
            let source: Vec<f64> = (0..nx * ny)
                .map(|k| ((k * 7919) % 101) as f64 / 7.0)
                .collect();
            let want = dense_solve(&source, nx, ny, h, 900.0, 0.7);
            let got = p.solve(&source);
            for (k, (a, b)) in got.values.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() < 1e-12 * b.abs().max(1.0),
                    "{nx}x{ny} block {k}: {a} {b}"
                );
            }
        }
    }

    /// The discrete operator `beta u - alpha laplacian(u)` with mirrored
    /// edges, applied directly.
    fn apply(u: &[f64], nx: usize, ny: usize, h: f64, alpha: f64, beta: f64) -> Vec<f64> {
        let at = |x: isize, y: isize| {
            let x = x.clamp(0, nx as isize - 1) as usize;
            let y = y.clamp(0, ny as isize - 1) as usize;
            u[y * nx + x]
        };
        let mut out = vec![0.0; nx * ny];
        for y in 0..ny as isize {
            for x in 0..nx as isize {
                let c = at(x, y);
                let lap =
                    (at(x - 1, y) + at(x + 1, y) + at(x, y - 1) + at(x, y + 1) - 4.0 * c) / (h * h);
                out[y as usize * nx + x as usize] = beta * c - alpha * lap;
            }
        }
        out
    }

    #[test]
    fn the_cosine_tables_are_orthonormal() {
        let n = 7;
        let c = dct_matrix(n);
        for a in 0..n {
            for b in 0..n {
                let dot: f64 = (0..n).map(|i| c[a * n + i] * c[b * n + i]).sum();
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-12, "{a} {b} {dot}");
            }
        }
    }

    #[test]
    fn solves_the_discrete_equation_exactly() {
        // A 12 x 5 block grid of 10 m blocks with an irregular source: the
        // solution put back into the operator gives the source.
        let grid = Grid::new(120.0, 50.0, 10.0);
        let p = Potential::new(&grid, params(900.0, 0.5, 10.0));
        let source: Vec<f64> = (0..60).map(|i| ((i * 37) % 11) as f64 / 7.0).collect();
        let f = p.solve(&source);
        let back = apply(&f.values, 12, 5, 10.0, 900.0, 0.5);
        for (a, b) in back.iter().zip(&source) {
            assert!((a - b).abs() < 1e-9, "{a} {b}");
        }
    }

    #[test]
    fn a_cosine_source_gives_the_analytic_solution() {
        // s(x) = cos(pi x / W) on [0, W] with zero flux: the continuous
        // solution is s / (beta + alpha (pi / W)^2); the discrete one
        // divides by beta + alpha (4 / h^2) sin^2(pi h / 2W), within
        // (pi h / W)^2 / 12 of it relatively.
        let (w, h) = (2000.0, 10.0);
        let grid = Grid::new(w, 40.0, h);
        let (alpha, beta) = (5625.0, 1.0);
        let p = Potential::new(&grid, params(alpha, beta, h));
        let (nx, ny, _) = p.shape();
        let source: Vec<f64> = (0..nx * ny)
            .map(|i| (PI * ((i % nx) as f64 + 0.5) * h / w).cos())
            .collect();
        let f = p.solve(&source);
        let continuous = 1.0 / (beta + alpha * (PI / w).powi(2));
        let discrete = 1.0 / (beta + alpha * 4.0 / (h * h) * (PI * h / (2.0 * w)).sin().powi(2));
        for (i, s) in source.iter().enumerate() {
            let u = f.values[i];
            assert!((u - s * discrete).abs() < 1e-12, "{u}");
            assert!((u - s * continuous).abs() <= s.abs() * continuous * 1e-4);
        }
        // By hand: 1 / (1 + 5625 pi^2 / 4e6) = 1 / 1.013879 = 0.9863109.
        assert!((continuous - 0.986_310_9).abs() < 1e-7);
    }

    #[test]
    fn a_uniform_source_gives_source_over_beta() {
        let grid = Grid::new(160.0, 80.0, 4.0);
        let p = Potential::new(&grid, params(5625.0, 2.0, 16.0));
        let (nx, ny, h) = p.shape();
        assert_eq!((nx, ny, h), (10, 5, 16.0));
        let f = p.solve(&vec![0.3; nx * ny]);
        assert!((f.at(37.0, 41.0) - 0.15).abs() < 1e-12);
        assert!((f.max - 0.15).abs() < 1e-12);
    }

    #[test]
    fn the_gradient_points_at_the_mass() {
        // One block of mass at (300, 100) on a 400 x 200 area: from
        // anywhere, the gradient points at it.
        let grid = Grid::new(400.0, 200.0, 4.0);
        let p = Potential::new(&grid, params(75.0 * 75.0, 1.0, 16.0));
        let blob = grid.cell_of(300.0, 100.0);
        let cells: Vec<f64> = (0..grid.len() as i32)
            .map(|i| {
                let (cx, cy) = (i % grid.nx, i / grid.nx);
                let near = (cx - blob.0).abs() <= 2 && (cy - blob.1).abs() <= 2;
                near as u8 as f64
            })
            .collect();
        let source = p.coarsen(|i| cells[i]);
        let f = p.solve(&source);
        for (x, y) in [(50.0, 50.0), (200.0, 150.0), (380.0, 20.0), (250.0, 100.0)] {
            let (gx, gy) = f.gradient(x, y);
            let (dx, dy) = (300.0 - x, 100.0 - y);
            let cos = (gx * dx + gy * dy) / (gx.hypot(gy) * dx.hypot(dy));
            assert!(cos > 0.95, "at ({x}, {y}): cos {cos}");
        }
        // It decays away from the mass.
        assert!(f.at(300.0, 100.0) > f.at(200.0, 100.0));
        assert!(f.at(200.0, 100.0) > f.at(100.0, 100.0));
        assert!(f.at(100.0, 100.0) > 0.0);
    }

    #[test]
    fn partial_blocks_average_what_they_hold() {
        // 10 x 3 fine cells in blocks of 4: block columns of 4, 4 and 2.
        let grid = Grid::new(40.0, 12.0, 4.0);
        let p = Potential::new(&grid, params(1.0, 1.0, 16.0));
        assert_eq!(p.shape(), (3, 1, 16.0));
        let cells: Vec<f64> = (0..30).map(|i| (i % 10) as f64).collect();
        assert_eq!(p.coarsen(|i| cells[i]), vec![1.5, 5.5, 8.5]);
    }

    #[test]
    fn a_words_changed_cells_mark_their_blocks_and_only_those() {
        // Rows shorter than a word (several rows a word), longer ones, and
        // sides that are not a multiple of the block.
        for (w, h, cell, block) in [
            (50.0, 70.0, 10.0, 30.0),
            (1000.0, 90.0, 10.0, 80.0),
            (130.0, 400.0, 10.0, 40.0),
            (20.0, 20.0, 10.0, 10.0),
        ] {
            let p = Potential::new(&Grid::new(w, h, cell), params(900.0, 1.0, block));
            let cells = p.fine_nx * p.fine_ny;
            let mut state = 0x9E37_79B9_7F4A_7C15u64;
            for _ in 0..20 {
                let mut words = vec![0u64; cells.div_ceil(64)];
                let mut want = vec![false; p.nx * p.ny];
                for _ in 0..(cells / 9).max(1) {
                    state = state
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let i = (state >> 33) as usize % cells;
                    words[i / 64] |= 1 << (i % 64);
                    let (cx, cy) = (i % p.fine_nx, i / p.fine_nx);
                    want[(cy / p.factor) * p.nx + cx / p.factor] = true;
                }
                let mut got = vec![false; p.nx * p.ny];
                for (k, &bits) in words.iter().enumerate() {
                    p.mark_blocks(k * 64, bits, &mut got);
                }
                assert_eq!(got, want, "{w} x {h} m, {block} m blocks");
            }
        }
    }

    #[test]
    fn recoarsening_the_changed_blocks_is_coarsening_the_whole_map() {
        // 3-cell blocks over 10 x 7 cells: partial last column and row.
        let p = Potential::new(&Grid::new(100.0, 70.0, 10.0), params(900.0, 1.0, 30.0));
        assert_eq!(p.shape(), (4, 3, 30.0));
        let mut map: Vec<f64> = (0..70).map(|k| ((k * 37) % 11) as f64 / 13.0).collect();
        let mut means = p.coarsen(|k| map[k]);
        let mut changed = vec![0u64; 2];
        for k in [0, 9, 33, 64, 69] {
            map[k] += 0.1 * k as f64 + 0.01;
            changed[k / 64] |= 1 << (k % 64);
        }
        p.recoarsen(|k| map[k], &changed, &mut means);
        let whole = p.coarsen(|k| map[k]);
        assert_eq!(
            means.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            whole.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        // Only the changed blocks are computed again: a change left out of
        // `changed` stays out of the means.
        map[40] += 1.0;
        p.recoarsen(|k| map[k], &[0, 0], &mut means);
        assert_eq!(means, whole);
    }

    #[test]
    fn zero_flux_at_a_closed_block_by_hand() {
        // Three 10 m blocks in a row, the third closed; alpha / h^2 = 1,
        // beta = 1, a unit source on the first. Zero flux at the closed
        // block's face: 2 u0 - u1 = 1 and 2 u1 - u0 = 0, so u0 = 2/3,
        // u1 = 1/3. The rectangle's solve leaks into the third block:
        // 2 u0 - u1 = 1, 3 u1 - u0 - u2 = 0, 2 u2 - u1 = 0, so u0 = 0.625,
        // u1 = 0.25, u2 = 0.125.
        let grid = Grid::new(30.0, 10.0, 10.0);
        let p = Potential::new(&grid, params(100.0, 1.0, 10.0)).with_area(|i| i != 2);
        let f = p.solve(&[1.0, 0.0, 0.0]);
        assert!((f.values[0] - 2.0 / 3.0).abs() < 1e-9, "{:?}", f.values);
        assert!((f.values[1] - 1.0 / 3.0).abs() < 1e-9, "{:?}", f.values);
        assert_eq!(f.values[2], 0.0);
        assert!(f.iterations > 0);
        let rect = Potential::new(&grid, params(100.0, 1.0, 10.0)).solve(&[1.0, 0.0, 0.0]);
        for (u, want) in rect.values.iter().zip([0.625, 0.25, 0.125]) {
            assert!((u - want).abs() < 1e-12, "{:?}", rect.values);
        }
        // Read between the last two blocks' centres, the closed one does
        // not count.
        assert!((f.at(17.5, 5.0) - 1.0 / 3.0).abs() < 1e-9);
    }

    #[test]
    fn an_area_with_every_block_open_is_the_rectangle_bit_for_bit() {
        let grid = Grid::new(120.0, 50.0, 10.0);
        let source: Vec<f64> = (0..60).map(|i| ((i * 37) % 11) as f64 / 7.0).collect();
        let p = Potential::new(&grid, params(900.0, 0.5, 10.0));
        let open = p.clone().with_area(|_| true);
        assert_eq!(open.solve(&source), p.solve(&source));
    }

    /// A 40 x 20 block grid whose column 20 is closed but for rows at or
    /// above `gap` (none when `gap` is 20).
    fn walled(gap: usize) -> Potential {
        let grid = Grid::new(400.0, 200.0, 10.0);
        Potential::new(&grid, params(75.0 * 75.0, 1.0, 10.0))
            .with_area(move |i| !(i % 40 == 20 && i / 40 < gap))
    }

    #[test]
    fn the_masked_solution_satisfies_the_masked_equation() {
        let p = walled(12);
        let mask = p.mask.clone().unwrap();
        let fine = &mask.levels[0];
        let source: Vec<f64> = (0..800).map(|i| ((i * 53) % 17) as f64 / 9.0).collect();
        let f = p.solve(&source);
        let mut back = vec![0.0; 800];
        p.apply_open(&f.values, &mask, &mut back);
        let norm = source.iter().map(|s| s * s).sum::<f64>().sqrt();
        let mut residual = 0.0;
        for (k, (a, s)) in back.iter().zip(&source).enumerate() {
            let want = if mask.levels[0].open[k] { *s } else { 0.0 };
            residual += (a - want) * (a - want);
        }
        assert!(residual.sqrt() <= RELATIVE_RESIDUAL * norm, "{residual}");
        // The operator by hand at an open block beside the wall (20 is
        // closed, so (19, 0) has its west and north neighbours only):
        // (beta + 2 k) u - k (u_west + u_north), k = alpha / h^2.
        let (i, k) = (19, 5625.0 / 100.0);
        let by_hand = (1.0 + 2.0 * k) * f.values[i] - k * (f.values[i - 1] + f.values[i + 40]);
        assert!((back[i] - by_hand).abs() < 1e-9);
        assert_eq!(fine.faces[i], 0b1001);
        // The condition number bounds the work: 1 + 8 alpha / (beta h^2)
        // = 451 here, some 21 x ln(1e8) / 2 = 195 iterations at most with
        // the diagonal alone for a preconditioner; the V-cycle takes 15.
        assert!(f.iterations > 5 && f.iterations < 30, "{}", f.iterations);
        // From the solution itself, nothing is left to do.
        assert_eq!(p.solve_from(&source, Some(&f)).iterations, 0);
    }

    #[test]
    fn the_v_cycle_is_symmetric_and_positive() {
        // Conjugate gradients need a symmetric positive definite
        // preconditioner: a . M b = b . M a, and a . M a > 0, on the open
        // blocks of the walled area (four levels: 40 x 20 down to 5 x 3).
        let p = walled(12);
        let mask = p.mask.clone().unwrap();
        let levels = &mask.levels[..];
        let mut work = Work::for_levels(levels);
        assert_eq!(levels.len(), 4);
        assert_eq!((levels[3].nx, levels[3].ny), (5, 3));
        let on_open = |v: Vec<f64>| -> Vec<f64> {
            v.iter()
                .zip(mask.levels[0].open.iter())
                .map(|(v, &o)| if o { *v } else { 0.0 })
                .collect()
        };
        let a = on_open((0..800).map(|i| ((i * 53) % 17) as f64 - 8.0).collect());
        let b = on_open(
            (0..800)
                .map(|i| ((i * 29) % 13) as f64 / 3.0 - 2.0)
                .collect(),
        );
        let (mut ma, mut mb) = (vec![0.0; 800], vec![0.0; 800]);
        v_cycle(levels, &mut work, &a, &mut ma);
        v_cycle(levels, &mut work, &b, &mut mb);
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(x, y)| x * y).sum::<f64>();
        let (amb, bma) = (dot(&a, &mb), dot(&b, &ma));
        assert!(
            (amb - bma).abs() <= 1e-12 * amb.abs().max(1.0),
            "{amb} {bma}"
        );
        assert!(dot(&a, &ma) > 0.0 && dot(&b, &mb) > 0.0);
        // Closed blocks stay out of it.
        assert!(
            ma.iter()
                .zip(mask.levels[0].open.iter())
                .all(|(v, &o)| o || *v == 0.0)
        );
    }

    #[test]
    fn the_potential_does_not_cross_a_wall_and_flows_around_one() {
        // Mass at the bottom left; a wall down the middle.
        let source: Vec<f64> = (0..800)
            .map(|i| ((i % 40) < 5 && (i / 40) < 5) as u8 as f64)
            .collect();
        // A whole wall: nothing reaches the right half.
        let f = walled(20).solve(&source);
        assert!((21..40).all(|x| (0..20).all(|y| f.values[y * 40 + x] == 0.0)));
        // The rectangle's potential goes through (the cosine solve).
        let grid = Grid::new(400.0, 200.0, 10.0);
        let rect = Potential::new(&grid, params(75.0 * 75.0, 1.0, 10.0)).solve(&source);
        assert!(rect.values[2 * 40 + 25] > 0.0);
        // A gap at the top: right of the wall near the bottom, the
        // gradient leads up towards the gap, not through the wall to the
        // mass; without the wall it points left, at the mass.
        let f = walled(16).solve(&source);
        let (gx, gy) = f.gradient(235.0, 25.0);
        assert!(gy > 0.0 && gy > gx.abs(), "({gx}, {gy})");
        let (rx, ry) = rect.gradient(235.0, 25.0);
        assert!(rx < 0.0 && rx.abs() > ry.abs(), "({rx}, {ry})");
        assert!(f.values[2 * 40 + 25] > 0.0);
    }
}
