//! A serial chain of revolute joints with full rigid-body dynamics (DESIGN §10): the mass
//! matrix by the composite-rigid-body algorithm (CRBA), the bias forces (Coriolis, centrifugal,
//! gravity, friction) by the recursive Newton–Euler algorithm (RNEA), both in Featherstone's
//! spatial-vector form with nalgebra, and forward dynamics `q̈ = H⁻¹(τ − C)` by Cholesky.
//!
//! Geometry: joint `i` turns about the z axis of link `i`'s frame, whose origin is at the
//! joint; the next joint sits `length` along that frame's x axis, after a fixed `twist` about
//! x (0 for every link: a planar arm, the default). The base frame's y axis points up and
//! gravity pulls along −y, so the default 7-link arm moves in a vertical plane. Each link is a
//! uniform rod (centre of mass at half its length) with a small radius for its axial inertia.
//! Joints have viscous friction and a torque limit.

use super::ParamError;
use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};
use serde::{Deserialize, Serialize};
use std::sync::Mutex;

/// One link and the joint that drives it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// Length (m): the distance from this joint to the next.
    pub length: f64,
    /// Mass (kg).
    pub mass: f64,
    /// Radius of the rod (m), for its inertia about its own axis.
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Fixed rotation about the link's x axis before the next joint (rad); 0: planar.
    #[serde(default)]
    pub twist: f64,
    /// Viscous joint friction (N·m·s/rad).
    #[serde(default)]
    pub friction: f64,
    /// Torque limit of the joint's motor (N·m).
    pub torque_max: f64,
}

fn default_radius() -> f64 {
    0.02
}

/// A chain description (the `--plant manipulator` JSON file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManipulatorParams {
    pub links: Vec<Link>,
    /// Gravity (m/s²), along −y of the base frame.
    #[serde(default = "default_g")]
    pub g: f64,
}

fn default_g() -> f64 {
    9.81
}

impl Default for ManipulatorParams {
    /// The paper's arm: 7 links of 1 m and 1 kg in a vertical plane.
    fn default() -> Self {
        let link = Link { length: 1.0, mass: 1.0, radius: 0.02, twist: 0.0, friction: 0.5, torque_max: 500.0 };
        ManipulatorParams { links: vec![link; 7], g: 9.81 }
    }
}

/// Why a chain file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChainError {
    #[error(transparent)]
    Read(#[from] crate::fuzzy::format::FormatError),
    #[error("{}:{line}: {message}", path.display())]
    Json { path: std::path::PathBuf, line: usize, message: String },
    #[error("{}: {source}", path.display())]
    Invalid { path: std::path::PathBuf, source: ParamError },
}

impl From<ChainError> for String {
    fn from(e: ChainError) -> String {
        e.to_string()
    }
}

/// Most joints a chain may have.
pub const MAX_JOINTS: usize = 32;

impl ManipulatorParams {
    /// Every field checked once, each error naming the link and field.
    pub fn check(&self) -> Result<(), ParamError> {
        if self.links.is_empty() || self.links.len() > MAX_JOINTS {
            return Err(ParamError::Links { max: MAX_JOINTS, found: self.links.len() });
        }
        super::check_params(&[], &[("g", self.g)])?;
        for (i, l) in self.links.iter().enumerate() {
            let field = |name: &str| format!("links[{i}].{name}");
            super::check_params(
                &[
                    (&field("length"), l.length),
                    (&field("mass"), l.mass),
                    (&field("radius"), l.radius),
                    (&field("torque_max"), l.torque_max),
                ],
                &[(&field("friction"), l.friction)],
            )?;
            if !l.twist.is_finite() {
                return Err(ParamError::NotFinite { field: field("twist"), found: l.twist });
            }
        }
        Ok(())
    }

    /// Reads a chain file; errors name the file and the field.
    pub fn load(path: &std::path::Path) -> Result<ManipulatorParams, ChainError> {
        let text = crate::fuzzy::format::read_text(path)?;
        let p: ManipulatorParams = serde_json::from_str(&text).map_err(|e| ChainError::Json {
            path: path.to_path_buf(),
            line: e.line(),
            message: e.to_string(),
        })?;
        p.check().map_err(|source| ChainError::Invalid { path: path.to_path_buf(), source })?;
        Ok(p)
    }
}

/// RNEA's per-link buffers, borrowed from [`Work`].
struct Frames<'w> {
    v: &'w mut [Vector6<f64>],
    a: &'w mut [Vector6<f64>],
    f: &'w mut [Vector6<f64>],
}

/// The cross-product matrix `[v]×`.
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// A spatial motion transform from frame A to frame B: `E` rotates A's coordinates into B's,
/// `r` is B's origin in A's coordinates. Applied to motion vectors `[ω; v]`.
#[derive(Debug, Clone, Copy)]
struct Xform {
    e: Matrix3<f64>,
    r: Vector3<f64>,
}

impl Xform {
    fn motion(&self, m: &Vector6<f64>) -> Vector6<f64> {
        let w = Vector3::new(m[0], m[1], m[2]);
        let v = Vector3::new(m[3], m[4], m[5]);
        let w2 = self.e * w;
        let v2 = self.e * (v - self.r.cross(&w));
        Vector6::new(w2.x, w2.y, w2.z, v2.x, v2.y, v2.z)
    }

    /// `Xᵀ f`: a force in B's coordinates to A's.
    fn force_back(&self, f: &Vector6<f64>) -> Vector6<f64> {
        let n = Vector3::new(f[0], f[1], f[2]);
        let fl = Vector3::new(f[3], f[4], f[5]);
        let fl2 = self.e.transpose() * fl;
        let n2 = self.e.transpose() * n + self.r.cross(&fl2);
        Vector6::new(n2.x, n2.y, n2.z, fl2.x, fl2.y, fl2.z)
    }

    /// The 6×6 motion transform `[E 0; −E·[r]× E]`.
    #[cfg(test)]
    fn matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        self.write_matrix(&mut x);
        x
    }

    /// Writes the 6×6 motion transform into `x` (every entry), in place.
    #[inline]
    fn write_matrix(&self, x: &mut Matrix6<f64>) {
        let erx = -self.e * skew(&self.r);
        let (x, e, erx) = (&mut x.data.0, &self.e.data.0, &erx.data.0);
        for c in 0..3 {
            x[c] = [e[c][0], e[c][1], e[c][2], erx[c][0], erx[c][1], erx[c][2]];
            x[c + 3] = [0.0, 0.0, 0.0, e[c][0], e[c][1], e[c][2]];
        }
    }
}

/// Spatial cross product for motions, `v ×ₘ m`.
fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let (w, vl) = (Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
    let (mw, mv) = (Vector3::new(m[0], m[1], m[2]), Vector3::new(m[3], m[4], m[5]));
    let a = w.cross(&mw);
    let b = w.cross(&mv) + vl.cross(&mw);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Spatial cross product for forces, `v ×f f`.
fn cross_force(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let (w, vl) = (Vector3::new(v[0], v[1], v[2]), Vector3::new(v[3], v[4], v[5]));
    let (n, fl) = (Vector3::new(f[0], f[1], f[2]), Vector3::new(f[3], f[4], f[5]));
    let a = w.cross(&n) + vl.cross(&fl);
    let b = w.cross(&fl);
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

/// Where a joint's 6×6 motion transform `x = [E 0; −E·[r]× E]` can be nonzero: bit `k` of
/// `mask[c]` is set when `x[k, c]` can be. In any chain the offset `r` lies along x, so `[r]×`
/// and the lower-left block have a zero first column, and the upper-right block is zero.
const ANY_TWIST: [u8; 6] = [0b000111, 0b111111, 0b111111, 0b111000, 0b111000, 0b111000];

/// The same for a planar chain (every twist 0): `E` turns about z only, `E = [c s 0; −s c 0;
/// 0 0 1]`, and the lower-left block is `[0 0 s·l; 0 0 c·l; 0 −l 0]`.
const PLANAR: [u8; 6] = [0b000011, 0b100011, 0b011100, 0b011000, 0b011000, 0b100000];

/// `xᵀ·i·x` for a joint transform `x` whose nonzeros lie in `mask` (see [`ANY_TWIST`]), as
/// nalgebra computes `x.transpose() * i * x`: `(xᵀ·i)·x`, each entry the same products summed
/// in the same order, the products with a structural zero factor left out. Leaving out `±0`
/// terms can change only the sign of an entry that is zero, never its value (tested).
#[inline(always)]
fn congruence(x: &Matrix6<f64>, i: &Matrix6<f64>, mask: &[u8; 6]) -> Matrix6<f64> {
    // Column-major storage: `x.data.0[c]` is column c.
    let (x, i) = (&x.data.0, &i.data.0);
    // (xᵀ·i)[r, c] = column r of x · column c of i, kept by rows. The six rows and columns are
    // written out so that each `mask[r]` is a constant and each sum compiles to its products.
    let row = |r: usize| -> [f64; 6] { std::array::from_fn(|c| dot(&x[r], &i[c], mask[r])) };
    let p = [row(0), row(1), row(2), row(3), row(4), row(5)];
    // ((xᵀ·i)·x)[r, c] = row r of p · column c of x.
    let col = |c: usize| -> [f64; 6] { std::array::from_fn(|r| dot(&p[r], &x[c], mask[c])) };
    Matrix6::from_data(nalgebra::ArrayStorage([col(0), col(1), col(2), col(3), col(4), col(5)]))
}

/// `xᵀ·f` for a joint transform `x`, as nalgebra computes `x.transpose() * f`, without the
/// structural zeros (see [`congruence`]).
#[inline(always)]
fn transpose_apply(x: &Matrix6<f64>, f: &Vector6<f64>, mask: &[u8; 6]) -> Vector6<f64> {
    let (x, f) = (&x.data.0, &f.data.0[0]);
    let d = |r: usize| dot(&x[r], f, mask[r]);
    Vector6::new(d(0), d(1), d(2), d(3), d(4), d(5))
}

/// Solves `h·x = b` in place by Cholesky (`h` n×n column-major, overwritten by its factor):
/// nalgebra's `Cholesky::new(h)?.solve_mut(b)` operation for operation — the same products and
/// sums in the same order, its dot product's eight accumulators included — without its
/// dynamic-size machinery (tested to the bit). `false` when `h` is not positive definite.
fn cholesky_solve(h: &mut [f64], n: usize, b: &mut [f64]) -> bool {
    // Column j minus its multiples of the earlier columns, then over the root of its diagonal.
    for j in 0..n {
        let (done, rest) = h.split_at_mut(j * n);
        let col_j = &mut rest[j..n];
        for col_k in done.chunks_exact(n) {
            let factor = -col_k[j];
            for (y, &x) in col_j.iter_mut().zip(&col_k[j..]) {
                *y += factor * x;
            }
        }
        let diag = h[j * n + j];
        // nalgebra refuses a zero, negative or NaN pivot.
        if diag.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return false;
        }
        let root = diag.sqrt();
        h[j * n + j] = root;
        for v in &mut h[j * n + j + 1..(j + 1) * n] {
            *v /= root;
        }
    }
    // L·y = b, by columns.
    for (i, col) in h.chunks_exact(n).enumerate() {
        let coeff = b[i] / col[i];
        b[i] = coeff;
        for (y, &x) in b[i + 1..].iter_mut().zip(&col[i + 1..]) {
            *y += -coeff * x;
        }
    }
    // Lᵀ·x = y, by dot products.
    for i in (0..n).rev() {
        let dot = nalgebra_dot(&h[i * n + i + 1..(i + 1) * n], &b[i + 1..n]);
        b[i] = (b[i] - dot) / h[i * n + i];
    }
    true
}

/// nalgebra's dot product of two dynamic vectors: eight accumulators over whole blocks of
/// eight, folded pairwise, then the rest one by one.
fn nalgebra_dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 8];
    let mut k = 0;
    while a.len() - k >= 8 {
        for (j, acc) in acc.iter_mut().enumerate() {
            *acc += a[k + j] * b[k + j];
        }
        k += 8;
    }
    let mut res = 0.0;
    res += acc[0] + acc[4];
    res += acc[1] + acc[5];
    res += acc[2] + acc[6];
    res += acc[3] + acc[7];
    for k in k..a.len() {
        res += a[k] * b[k];
    }
    res
}

/// Where a link's spatial inertia about its joint can be nonzero, by rows: its centre of mass
/// lies along x, so `I = [Ī m·[c]×; m·[c]×ᵀ m·1]` with `Ī` diagonal and `[c]×` holding only
/// `±c` at (1, 2) and (2, 1).
const INERTIA_ROWS: [u8; 6] = [0b000001, 0b100010, 0b010100, 0b001000, 0b010100, 0b100010];

/// `I·x` for a link inertia by rows (see [`INERTIA_ROWS`]), as nalgebra computes `I * x`,
/// without the structural zeros.
#[inline(always)]
fn inertia_apply(rows: &Matrix6<f64>, x: &Vector6<f64>) -> Vector6<f64> {
    let (rows, x) = (&rows.data.0, &x.data.0[0]);
    let d = |r: usize| dot(&rows[r], x, INERTIA_ROWS[r]);
    Vector6::new(d(0), d(1), d(2), d(3), d(4), d(5))
}

/// `Σ a[k]·b[k]` over the `k` set in `mask` (never empty), summed from the lowest up as
/// nalgebra's products sum.
#[inline(always)]
fn dot(a: &[f64; 6], b: &[f64; 6], mask: u8) -> f64 {
    let first = mask.trailing_zeros() as usize;
    let mut sum = a[first] * b[first];
    for k in first + 1..6 {
        if mask & (1 << k) != 0 {
            sum += a[k] * b[k];
        }
    }
    sum
}

fn rot_z(q: f64) -> Matrix3<f64> {
    let (s, c) = q.sin_cos();
    // Coordinates in the parent frame into the rotated child frame: Rz(q)ᵀ.
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// The chain, with each link's spatial inertia about its joint and the fixed part of each
/// joint's transform precomputed.
#[derive(Debug)]
pub struct Manipulator {
    params: ManipulatorParams,
    inertia: Vec<Matrix6<f64>>,
    /// The same inertias by rows (`inertia_rows[i].data.0[r]` is row r).
    inertia_rows: Vec<Matrix6<f64>>,
    /// The fixed rotation and offset of joint `i` in link `i − 1`'s frame.
    fixed: Vec<(Matrix3<f64>, Vector3<f64>)>,
    /// Every twist is 0: the joint transforms have [`PLANAR`]'s zeros.
    planar: bool,
    /// Buffers of one evaluation, allocated once: the dynamics run 4,000 times a simulated
    /// second and allocate nothing. An evaluation that finds them in use (an arm shared between
    /// threads) works in buffers of its own.
    work: Mutex<Work>,
}

impl Clone for Manipulator {
    fn clone(&self) -> Self {
        Manipulator::new(self.params.clone())
    }
}

/// The buffers [`Manipulator`]'s algorithms work in.
#[derive(Debug)]
struct Work {
    xs: Vec<Xform>,
    /// RNEA's link velocities, accelerations and forces.
    v: Vec<Vector6<f64>>,
    a: Vec<Vector6<f64>>,
    f: Vec<Vector6<f64>>,
    /// CRBA's 6×6 transforms and composite inertias.
    xm: Vec<Matrix6<f64>>,
    ic: Vec<Matrix6<f64>>,
    /// The limited torques, the bias forces, zero accelerations.
    tau: Vec<f64>,
    bias: Vec<f64>,
    zeros: Vec<f64>,
    /// The mass matrix, which the Cholesky solve overwrites with its factor.
    h: DMatrix<f64>,
}

impl Work {
    fn new(n: usize) -> Self {
        let z6 = Vector6::zeros();
        Work {
            xs: Vec::with_capacity(n),
            v: vec![z6; n],
            a: vec![z6; n],
            f: vec![z6; n],
            xm: vec![Matrix6::zeros(); n],
            ic: Vec::with_capacity(n),
            tau: vec![0.0; n],
            bias: vec![0.0; n],
            zeros: vec![0.0; n],
            h: DMatrix::zeros(n, n),
        }
    }
}

impl Manipulator {
    /// The chain of `params` (which must have passed [`ManipulatorParams::check`]).
    pub fn new(params: ManipulatorParams) -> Self {
        let inertia: Vec<Matrix6<f64>> = params
            .links
            .iter()
            .map(|l| {
                let m = l.mass;
                let c = Vector3::new(0.5 * l.length, 0.0, 0.0);
                let axial = 0.5 * m * l.radius * l.radius;
                let transverse = m * (3.0 * l.radius * l.radius + l.length * l.length) / 12.0;
                let ic = Matrix3::from_diagonal(&Vector3::new(axial, transverse, transverse));
                let cx = skew(&c);
                let mut i = Matrix6::zeros();
                i.fixed_view_mut::<3, 3>(0, 0).copy_from(&(ic + m * cx * cx.transpose()));
                i.fixed_view_mut::<3, 3>(0, 3).copy_from(&(m * cx));
                i.fixed_view_mut::<3, 3>(3, 0).copy_from(&(m * cx.transpose()));
                i.fixed_view_mut::<3, 3>(3, 3).copy_from(&(m * Matrix3::identity()));
                i
            })
            .collect();
        let fixed = (0..params.links.len())
            .map(|i| {
                if i == 0 {
                    (Matrix3::identity(), Vector3::zeros())
                } else {
                    let p = &params.links[i - 1];
                    (rot_x(p.twist), Vector3::new(p.length, 0.0, 0.0))
                }
            })
            .collect();
        let work = Mutex::new(Work::new(params.links.len()));
        let planar = params.links.iter().all(|l| l.twist == 0.0);
        let inertia_rows = inertia.iter().map(Matrix6::transpose).collect();
        Manipulator { params, inertia, inertia_rows, fixed, planar, work }
    }

    pub fn params(&self) -> &ManipulatorParams {
        &self.params
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.params.links.len()
    }

    /// Parent → link `i` transforms at configuration `q`, into `out`.
    fn transforms(&self, q: &[f64], out: &mut Vec<Xform>) {
        out.clear();
        out.extend(q.iter().zip(&self.fixed).map(|(&qi, &(e_fixed, r))| Xform { e: rot_z(qi) * e_fixed, r }));
    }

    /// RNEA on the transforms `xs`: the joint torques into `tau`, with the link motions and
    /// forces in `w`'s buffers.
    fn rnea(&self, xs: &[Xform], qd: &[f64], qdd: &[f64], w: &mut Frames<'_>, tau: &mut [f64]) {
        let n = self.joints();
        let s = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
        // Gravity as an upward acceleration of the base.
        let a0 = Vector6::new(0.0, 0.0, 0.0, 0.0, self.params.g, 0.0);
        let Frames { v, a, f } = w;
        for i in 0..n {
            let (vp, ap) = if i == 0 { (Vector6::zeros(), a0) } else { (v[i - 1], a[i - 1]) };
            v[i] = xs[i].motion(&vp) + s * qd[i];
            a[i] = xs[i].motion(&ap) + s * qdd[i] + cross_motion(&v[i], &(s * qd[i]));
            let inertia = &self.inertia_rows[i];
            f[i] = inertia_apply(inertia, &a[i]) + cross_force(&v[i], &inertia_apply(inertia, &v[i]));
        }
        for i in (0..n).rev() {
            tau[i] = f[i][2] + self.params.links[i].friction * qd[i];
            if i > 0 {
                let back = xs[i].force_back(&f[i]);
                f[i - 1] += back;
            }
        }
    }

    /// CRBA on the transforms `xs`, into `h` (every entry written), with the 6×6 transforms
    /// and composite inertias in `xm` and `ic`.
    fn crba(&self, xs: &[Xform], xm: &mut [Matrix6<f64>], ic: &mut Vec<Matrix6<f64>>, h: &mut DMatrix<f64>) {
        for (m, x) in xm.iter_mut().zip(xs) {
            x.write_matrix(m);
        }
        ic.clear();
        ic.extend_from_slice(&self.inertia);
        if self.planar { Self::crba_sums::<true>(xm, ic, h) } else { Self::crba_sums::<false>(xm, ic, h) }
    }

    /// CRBA's sums, compiled for the planar transforms' zeros or for any chain's.
    fn crba_sums<const PLANAR_CHAIN: bool>(xm: &[Matrix6<f64>], ic: &mut [Matrix6<f64>], h: &mut DMatrix<f64>) {
        let n = xm.len();
        let mask = if PLANAR_CHAIN { &PLANAR } else { &ANY_TWIST };
        for i in (1..n).rev() {
            let add = congruence(&xm[i], &ic[i], mask);
            ic[i - 1] += add;
        }
        for i in 0..n {
            // `ic[i]·s` is column 2 of `ic[i]` (the other products are ±0).
            let mut f: Vector6<f64> = ic[i].column(2).into_owned();
            h[(i, i)] = f[2];
            let mut j = i;
            while j > 0 {
                f = transpose_apply(&xm[j], &f, mask);
                j -= 1;
                h[(i, j)] = f[2];
                h[(j, i)] = f[2];
            }
        }
    }

    /// Runs `f` in the arm's buffers, or in fresh ones when another thread holds them.
    fn with_work<R>(&self, f: impl FnOnce(&mut Work) -> R) -> R {
        match self.work.try_lock() {
            Ok(mut w) => f(&mut w),
            Err(_) => f(&mut Work::new(self.joints())),
        }
    }

    /// Inverse dynamics (RNEA): the joint torques that give accelerations `qdd` at `(q, qd)`,
    /// with gravity and joint friction.
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let mut tau = vec![0.0; self.joints()];
        self.with_work(|Work { xs, v, a, f, .. }| {
            self.transforms(q, xs);
            self.rnea(xs, qd, qdd, &mut Frames { v, a, f }, &mut tau);
        });
        tau
    }

    /// The joint-space mass matrix (CRBA).
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.joints();
        let mut h = DMatrix::zeros(n, n);
        self.with_work(|Work { xs, xm, ic, .. }| {
            self.transforms(q, xs);
            self.crba(xs, xm, ic, &mut h);
        });
        h
    }

    /// Forward dynamics: the accelerations under torques `tau` (already limited). `None` if the
    /// mass matrix is not positive definite (it always is for a valid chain).
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Option<Vec<f64>> {
        let mut qdd = vec![0.0; self.joints()];
        self.with_work(|w| self.forward_dynamics_into(w, q, qd, tau, &mut qdd)).then_some(qdd)
    }

    /// [`Manipulator::forward_dynamics`] in `w`'s buffers into `qdd`, allocating nothing; `false` (and
    /// no solution in `qdd`) if the mass matrix is not positive definite.
    fn forward_dynamics_into(&self, w: &mut Work, q: &[f64], qd: &[f64], tau: &[f64], qdd: &mut [f64]) -> bool {
        let n = self.joints();
        let Work { xs, v, a, f, xm, ic, bias, zeros, h, .. } = w;
        self.transforms(q, xs);
        self.rnea(xs, qd, zeros, &mut Frames { v, a, f }, bias);
        for (r, (t, c)) in qdd.iter_mut().zip(tau.iter().zip(bias.iter())) {
            *r = t - c;
        }
        self.crba(xs, xm, ic, h);
        cholesky_solve(h.as_mut_slice(), n, qdd)
    }

    /// World positions (x, y, z) of each joint and the end effector (n + 1 points), from the
    /// base.
    pub fn joint_positions(&self, q: &[f64]) -> Vec<Vector3<f64>> {
        let mut out = vec![Vector3::zeros()];
        // World ← link rotation, and the link frame's origin.
        let mut rot = Matrix3::identity();
        let mut p = Vector3::zeros();
        let mut xs = Vec::with_capacity(q.len());
        self.transforms(q, &mut xs);
        for (i, x) in xs.iter().enumerate() {
            p += rot * x.r;
            if i > 0 {
                out.push(p);
            }
            rot *= x.e.transpose();
        }
        let last = self.params.links.last().map_or(0.0, |l| l.length);
        p += rot * Vector3::new(last, 0.0, 0.0);
        out.push(p);
        out
    }

    /// The end effector's world position.
    pub fn end_effector(&self, q: &[f64]) -> Vector3<f64> {
        self.joint_positions(q).pop().unwrap_or_else(Vector3::zeros)
    }

    /// Kinetic plus potential energy (conserved without friction or torque).
    pub fn energy(&self, q: &[f64], qd: &[f64]) -> f64 {
        let h = self.mass_matrix(q);
        let v = DVector::from_column_slice(qd);
        let kinetic = 0.5 * (v.transpose() * &h * &v)[(0, 0)];
        let pts = self.joint_positions(q);
        let potential: f64 = self
            .params
            .links
            .iter()
            .enumerate()
            .map(|(i, l)| l.mass * self.params.g * 0.5 * (pts[i].y + pts[i + 1].y))
            .sum();
        kinetic + potential
    }
}

impl super::Plant for Manipulator {
    /// `q₁…qₙ, q̇₁…q̇ₙ`.
    fn state_len(&self) -> usize {
        2 * self.joints()
    }

    fn input_len(&self) -> usize {
        self.joints()
    }

    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let n = self.joints();
        let (q, qd) = x.split_at(n);
        dx[..n].copy_from_slice(qd);
        let solved = self.with_work(|w| {
            let mut tau = std::mem::take(&mut w.tau);
            for ((t, u), l) in tau.iter_mut().zip(u).zip(&self.params.links) {
                *t = u.clamp(-l.torque_max, l.torque_max);
            }
            let solved = self.forward_dynamics_into(w, q, qd, &tau, &mut dx[n..]);
            w.tau = tau;
            solved
        });
        if !solved {
            dx[n..].iter_mut().for_each(|v| *v = f64::NAN);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// The structured products equal nalgebra's full ones on every joint transform of twisted
    /// and planar chains at random configurations, against random symmetric inertias.
    #[test]
    fn structured_products_are_nalgebras() {
        let mut rng = StdRng::seed_from_u64(7);
        let mut u = |scale: f64| scale * (2.0 * rng.random::<f64>() - 1.0);
        let mut checked = 0;
        for twist in [0.0, std::f64::consts::FRAC_PI_2, 0.7, -2.3] {
            let mut p = ManipulatorParams::default();
            p.links.iter_mut().enumerate().for_each(|(i, l)| {
                l.twist = if i % 2 == 1 { twist } else { 0.0 };
                l.length = 0.3 + 0.2 * i as f64;
            });
            let arm = Manipulator::new(p);
            assert_eq!(arm.planar, twist == 0.0);
            for _ in 0..300 {
                let q: Vec<f64> = (0..7).map(|_| u(4.0)).collect();
                let mut xs = Vec::new();
                arm.transforms(&q, &mut xs);
                let mut i = Matrix6::from_fn(|_, _| u(3.0));
                i = i + i.transpose();
                let f = Vector6::from_fn(|_, _| u(10.0));
                for x in xs.iter().skip(1).map(Xform::matrix) {
                    let masks: &[&[u8; 6]] = if twist == 0.0 { &[&PLANAR, &ANY_TWIST] } else { &[&ANY_TWIST] };
                    for &mask in masks {
                        let (full, mine) = (x.transpose() * i * x, congruence(&x, &i, mask));
                        assert!(full.iter().zip(mine.iter()).all(|(a, b)| a == b), "{full} vs {mine}");
                        let (full, mine) = (x.transpose() * f, transpose_apply(&x, &f, mask));
                        assert!(full.iter().zip(mine.iter()).all(|(a, b)| a == b), "{full} vs {mine}");
                        // The structure the products rely on.
                        for (c, &bits) in mask.iter().enumerate() {
                            assert!((0..6).filter(|r| bits & (1 << r) == 0).all(|r| x[(r, c)] == 0.0));
                        }
                    }
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 4 * 300 * 6);
    }

    /// One arm shared by threads, or whose buffers are in use, gives the same dynamics as an arm
    /// of its own.
    #[test]
    fn an_arm_shared_between_threads_computes_what_one_alone_does() {
        let arm = Manipulator::new(ManipulatorParams::default());
        let q = |k: usize| -> Vec<f64> { (0..7).map(|i| 0.1 * (k * 7 + i) as f64).collect() };
        let alone: Vec<Option<Vec<f64>>> =
            (0..200).map(|k| arm.forward_dynamics(&q(k), &q(k + 1), &q(k + 2))).collect();
        // The buffers held elsewhere: the evaluation works in its own.
        {
            let _held = arm.work.lock().unwrap();
            for (k, want) in alone.iter().enumerate().take(20) {
                assert_eq!(&arm.forward_dynamics(&q(k), &q(k + 1), &q(k + 2)), want);
                assert!(arm.work.try_lock().is_err());
            }
        }
        std::thread::scope(|s| {
            let handles: Vec<_> = (0..4)
                .map(|_| {
                    s.spawn(|| (0..200).map(|k| arm.forward_dynamics(&q(k), &q(k + 1), &q(k + 2))).collect::<Vec<_>>())
                })
                .collect();
            for h in handles {
                assert_eq!(h.join().unwrap(), alone);
            }
        });
    }

    /// The Cholesky solve is nalgebra's to the bit on positive definite matrices of 1 to 32 rows
    /// (past the dot product's blocks of eight), and refuses what nalgebra refuses.
    #[test]
    fn the_cholesky_solve_is_nalgebras() {
        use nalgebra::Cholesky;
        let mut rng = StdRng::seed_from_u64(9);
        let mut u = |scale: f64| scale * (2.0 * rng.random::<f64>() - 1.0);
        let (mut solved, mut refused) = (0, 0);
        for case in 0..400 {
            let n = 1 + case % 32;
            let a = DMatrix::from_fn(n, n, |_, _| u(2.0));
            let mut m = &a * a.transpose() + DMatrix::identity(n, n) * 1e-3;
            match case % 8 {
                // Not positive definite: a negative, zero or NaN pivot somewhere.
                5 => m[(n / 2, n / 2)] = -m[(n / 2, n / 2)] - 10.0,
                6 => m = DMatrix::zeros(n, n),
                7 => m[(n - 1, n - 1)] = f64::NAN,
                _ => {}
            }
            let b = DVector::from_fn(n, |_, _| u(100.0));
            let want = Cholesky::new(m.clone()).map(|c| c.solve(&b));
            let (mut h, mut x) = (m.as_slice().to_vec(), b.as_slice().to_vec());
            let ok = cholesky_solve(&mut h, n, &mut x);
            assert_eq!(ok, want.is_some(), "case {case}");
            if let Some(want) = want {
                let same = want.iter().zip(&x).all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(same, "case {case}: {want} vs {x:?}");
                solved += 1;
            } else {
                refused += 1;
            }
        }
        assert_eq!((solved, refused), (250, 150));
    }

    /// RNEA and CRBA with nalgebra's full products, as the arm computed them before the
    /// structured ones: the reference the fast path must equal.
    fn reference(arm: &Manipulator, q: &[f64], qd: &[f64], qdd: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
        let n = arm.joints();
        let mut xs = Vec::new();
        arm.transforms(q, &mut xs);
        let s = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
        let a0 = Vector6::new(0.0, 0.0, 0.0, 0.0, arm.params.g, 0.0);
        let (mut v, mut a, mut f) = (vec![Vector6::zeros(); n], vec![Vector6::zeros(); n], vec![Vector6::zeros(); n]);
        for i in 0..n {
            let (vp, ap) = if i == 0 { (Vector6::zeros(), a0) } else { (v[i - 1], a[i - 1]) };
            v[i] = xs[i].motion(&vp) + s * qd[i];
            a[i] = xs[i].motion(&ap) + s * qdd[i] + cross_motion(&v[i], &(s * qd[i]));
            f[i] = arm.inertia[i] * a[i] + cross_force(&v[i], &(arm.inertia[i] * v[i]));
        }
        let mut tau = vec![0.0; n];
        for i in (0..n).rev() {
            tau[i] = f[i][2] + arm.params.links[i].friction * qd[i];
            if i > 0 {
                let back = xs[i].force_back(&f[i]);
                f[i - 1] += back;
            }
        }
        let xm: Vec<Matrix6<f64>> = xs.iter().map(Xform::matrix).collect();
        let mut ic = arm.inertia.clone();
        for i in (1..n).rev() {
            let add = xm[i].transpose() * ic[i] * xm[i];
            ic[i - 1] += add;
        }
        let mut h = DMatrix::zeros(n, n);
        for i in 0..n {
            let mut f = ic[i] * s;
            h[(i, i)] = f[2];
            let mut j = i;
            while j > 0 {
                f = xm[j].transpose() * f;
                j -= 1;
                h[(i, j)] = f[2];
                h[(j, i)] = f[2];
            }
        }
        (tau, h)
    }

    /// The allocation-free, structured dynamics equal the full products on chains of 1 to 9
    /// links, planar and twisted, with random links, at random states; so do the forward
    /// dynamics the simulation integrates.
    #[test]
    fn structured_dynamics_are_nalgebras() {
        use crate::plant::Plant;
        let mut rng = StdRng::seed_from_u64(8);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * rng.random::<f64>();
        for case in 0..60 {
            let n = 1 + case % 9;
            let links = (0..n)
                .map(|_| Link {
                    length: u(0.1, 2.0),
                    mass: u(0.2, 5.0),
                    radius: u(0.005, 0.1),
                    twist: if case % 2 == 0 { 0.0 } else { u(-3.0, 3.0) },
                    friction: u(0.0, 1.0),
                    torque_max: u(5.0, 200.0),
                })
                .collect();
            let arm = Manipulator::new(ManipulatorParams { links, g: u(0.0, 12.0) });
            assert_eq!(arm.planar, case % 2 == 0);
            for _ in 0..20 {
                let mut draw = |scale: f64| -> Vec<f64> { (0..n).map(|_| u(-scale, scale)).collect() };
                let (q, qd, qdd, tau) = (draw(4.0), draw(3.0), draw(10.0), draw(300.0));
                let (want_tau, want_h) = reference(&arm, &q, &qd, &qdd);
                assert_eq!(arm.inverse_dynamics(&q, &qd, &qdd), want_tau);
                assert_eq!(arm.mass_matrix(&q), want_h);
                // The simulation's derivative: the old forward dynamics on the limited torques.
                let limited: Vec<f64> =
                    tau.iter().zip(&arm.params.links).map(|(t, l)| t.clamp(-l.torque_max, l.torque_max)).collect();
                let (bias, _) = reference(&arm, &q, &qd, &vec![0.0; n]);
                let rhs = DVector::from_iterator(n, limited.iter().zip(&bias).map(|(t, c)| t - c));
                let want: Vec<f64> = nalgebra::Cholesky::new(want_h).unwrap().solve(&rhs).iter().copied().collect();
                let x: Vec<f64> = q.iter().chain(&qd).copied().collect();
                let mut dx = vec![0.0; 2 * n];
                arm.derivative(0.0, &x, &tau, &mut dx);
                assert_eq!(dx[..n], qd[..]);
                assert_eq!(dx[n..], want[..]);
            }
        }
    }
}
