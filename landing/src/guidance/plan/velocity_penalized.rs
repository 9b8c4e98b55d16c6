//! The velocity-penalized (Euler-Poisson) solution through a state.

use crate::profiles::Kinematics;

/// The velocity-penalized (Euler-Poisson) solution z = c0 + c1 s + c2 e^(-k s) + c3 e^(k (s -
/// T)) from (z0, v0) to rest at 0 in T seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bvp {
    pub(super) k: f64,
    pub(super) t: f64,
    pub(super) c: [f64; 4],
}

impl Bvp {
    /// The solution from (z0, v0) to (0, 0) in `t` > 0 seconds with rate `k` [1/s].
    pub fn new(k: f64, t: f64, z0: f64, v0: f64) -> Option<Self> {
        let e = (-k * t).exp();
        #[rustfmt::skip]
        let m = nalgebra::Matrix4::new(
            1.0, 0.0, 1.0, e,
            0.0, 1.0, -k, k * e,
            1.0, t, e, 1.0,
            0.0, 1.0, -k * e, k,
        );
        let c = m.lu().solve(&nalgebra::Vector4::new(z0, v0, 0.0, 0.0))?;
        c.iter().all(|x| x.is_finite()).then(|| Bvp {
            k,
            t,
            c: [c[0], c[1], c[2], c[3]],
        })
    }

    pub(super) fn duration(&self) -> f64 {
        self.t
    }

    pub(super) fn at(&self, s: f64) -> Kinematics {
        let s = s.clamp(0.0, self.t);
        let (k, c) = (self.k, &self.c);
        let (em, ep) = ((-k * s).exp(), (k * (s - self.t)).exp());
        Kinematics {
            z: c[0] + c[1] * s + c[2] * em + c[3] * ep,
            vz: c[1] - k * c[2] * em + k * c[3] * ep,
            az: k * k * (c[2] * em + c[3] * ep),
        }
    }

    /// The least and the largest acceleration over the plan [m/s^2]: az = k^2 (c2 e^(-ks) +
    /// c3 e^(k(s-T))) has at most one stationary point, where e^(k(2s - T)) = c2 / c3.
    pub fn accel_range(&self) -> (f64, f64) {
        let (a0, a1) = (self.at(0.0).az, self.at(self.t).az);
        let (mut lo, mut hi) = (a0.min(a1), a0.max(a1));
        let ratio = self.c[2] / self.c[3];
        if ratio > 0.0 {
            let s = 0.5 * (self.t + ratio.ln() / self.k);
            if s > 0.0 && s < self.t {
                let a = self.at(s).az;
                lo = lo.min(a);
                hi = hi.max(a);
            }
        }
        (lo, hi)
    }
}
