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
use nalgebra::{Cholesky, DMatrix, DVector, Matrix3, Matrix6, Vector3, Vector6};
use serde::{Deserialize, Serialize};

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
pub struct ArmParams {
    pub links: Vec<Link>,
    /// Gravity (m/s²), along −y of the base frame.
    #[serde(default = "default_g")]
    pub g: f64,
}

fn default_g() -> f64 {
    9.81
}

impl Default for ArmParams {
    /// The paper's arm: 7 links of 1 m and 1 kg in a vertical plane.
    fn default() -> Self {
        let link = Link { length: 1.0, mass: 1.0, radius: 0.02, twist: 0.0, friction: 0.5, torque_max: 500.0 };
        ArmParams { links: vec![link; 7], g: 9.81 }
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

impl ArmParams {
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
    pub fn load(path: &std::path::Path) -> Result<ArmParams, ChainError> {
        let text = crate::fuzzy::format::read_text(path)?;
        let p: ArmParams = serde_json::from_str(&text).map_err(|e| ChainError::Json {
            path: path.to_path_buf(),
            line: e.line(),
            message: e.to_string(),
        })?;
        p.check().map_err(|source| ChainError::Invalid { path: path.to_path_buf(), source })?;
        Ok(p)
    }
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

    /// The 6×6 motion transform.
    fn matrix(&self) -> Matrix6<f64> {
        let mut x = Matrix6::zeros();
        let erx = -self.e * skew(&self.r);
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.e);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.e);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&erx);
        x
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

fn rot_z(q: f64) -> Matrix3<f64> {
    let (s, c) = q.sin_cos();
    // Coordinates in the parent frame into the rotated child frame: Rz(q)ᵀ.
    Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0)
}

fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c)
}

/// The chain, with each link's spatial inertia about its joint precomputed.
#[derive(Debug, Clone)]
pub struct Arm {
    params: ArmParams,
    inertia: Vec<Matrix6<f64>>,
}

impl Arm {
    /// The chain of `params` (which must have passed [`ArmParams::check`]).
    pub fn new(params: ArmParams) -> Self {
        let inertia = params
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
        Arm { params, inertia }
    }

    pub fn params(&self) -> &ArmParams {
        &self.params
    }

    /// Number of joints.
    pub fn joints(&self) -> usize {
        self.params.links.len()
    }

    /// Parent → link `i` transforms at configuration `q`.
    fn transforms(&self, q: &[f64]) -> Vec<Xform> {
        let mut out = Vec::with_capacity(q.len());
        for (i, &qi) in q.iter().enumerate() {
            let (e_fixed, r) = if i == 0 {
                (Matrix3::identity(), Vector3::zeros())
            } else {
                let p = &self.params.links[i - 1];
                (rot_x(p.twist), Vector3::new(p.length, 0.0, 0.0))
            };
            out.push(Xform { e: rot_z(qi) * e_fixed, r });
        }
        out
    }

    /// Inverse dynamics (RNEA): the joint torques that give accelerations `qdd` at `(q, qd)`,
    /// with gravity and joint friction.
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
        let n = self.joints();
        let xs = self.transforms(q);
        let s = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
        // Gravity as an upward acceleration of the base.
        let a0 = Vector6::new(0.0, 0.0, 0.0, 0.0, self.params.g, 0.0);
        let (mut v, mut a, mut f) = (vec![Vector6::zeros(); n], vec![Vector6::zeros(); n], vec![Vector6::zeros(); n]);
        for i in 0..n {
            let (vp, ap) = if i == 0 { (Vector6::zeros(), a0) } else { (v[i - 1], a[i - 1]) };
            v[i] = xs[i].motion(&vp) + s * qd[i];
            a[i] = xs[i].motion(&ap) + s * qdd[i] + cross_motion(&v[i], &(s * qd[i]));
            f[i] = self.inertia[i] * a[i] + cross_force(&v[i], &(self.inertia[i] * v[i]));
        }
        let mut tau = vec![0.0; n];
        for i in (0..n).rev() {
            tau[i] = f[i][2] + self.params.links[i].friction * qd[i];
            if i > 0 {
                let back = xs[i].force_back(&f[i]);
                f[i - 1] += back;
            }
        }
        tau
    }

    /// The joint-space mass matrix (CRBA).
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let n = self.joints();
        let xs: Vec<Matrix6<f64>> = self.transforms(q).iter().map(Xform::matrix).collect();
        let mut ic = self.inertia.clone();
        for i in (1..n).rev() {
            let add = xs[i].transpose() * ic[i] * xs[i];
            ic[i - 1] += add;
        }
        let s = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
        let mut h = DMatrix::zeros(n, n);
        for i in 0..n {
            let mut f = ic[i] * s;
            h[(i, i)] = f[2];
            let mut j = i;
            while j > 0 {
                f = xs[j].transpose() * f;
                j -= 1;
                h[(i, j)] = f[2];
                h[(j, i)] = f[2];
            }
        }
        h
    }

    /// Forward dynamics: the accelerations under torques `tau` (already limited). `None` if the
    /// mass matrix is not positive definite (it always is for a valid chain).
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Option<Vec<f64>> {
        let n = self.joints();
        let bias = self.inverse_dynamics(q, qd, &vec![0.0; n]);
        let rhs = DVector::from_iterator(n, tau.iter().zip(&bias).map(|(t, c)| t - c));
        let chol = Cholesky::new(self.mass_matrix(q))?;
        Some(chol.solve(&rhs).iter().copied().collect())
    }

    /// World positions (x, y, z) of each joint and the end effector (n + 1 points), from the
    /// base.
    pub fn joint_positions(&self, q: &[f64]) -> Vec<Vector3<f64>> {
        let mut out = vec![Vector3::zeros()];
        // World ← link rotation, and the link frame's origin.
        let mut rot = Matrix3::identity();
        let mut p = Vector3::zeros();
        for (i, x) in self.transforms(q).iter().enumerate() {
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

impl super::Plant for Arm {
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
        let tau: Vec<f64> =
            u.iter().zip(&self.params.links).map(|(t, l)| t.clamp(-l.torque_max, l.torque_max)).collect();
        dx[..n].copy_from_slice(qd);
        match self.forward_dynamics(q, qd, &tau) {
            Some(qdd) => dx[n..].copy_from_slice(&qdd),
            None => dx[n..].iter_mut().for_each(|v| *v = f64::NAN),
        }
    }
}
