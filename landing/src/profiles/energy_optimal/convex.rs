//! The independent check of the Pontryagin solution: a direct transcription of the
//! minimum-energy landing, solved as a conic program with clarabel.
//!
//! On N intervals of length d = t_f / N the thrust is held, u_k = T_k / T_max in
//! [T_min / T_max, 1], and the dynamics (eqs 21-22) are discretised exactly:
//! `v_{k+1} = v_k + (a_max u_k - g) d`, `z_{k+1} = z_k + v_k d + (a_max u_k - g) d^2 / 2`
//! (a_max = T_max / m). Rotor power is P = c omega^3 = P_max u^(3/2) (P_max = c omega_max^3,
//! thrust proportional to omega^2, eq 14), convex in u >= 0, so with epigraph variables
//! `s_k >= u_k^(3/2)`, i.e. `(s_k, 1, u_k)` in the power cone `s^(2/3) 1^(1/3) >= |u|`, the
//! problem "minimise `P_max d sum s_k` subject to z_0 = h, v_0 = 0, z_N = 0,
//! -v_touchdown <= v_N <= 0, z_k >= 0" is convex for a fixed t_f. Its optimum is a
//! piecewise-constant thrust, a restriction of the continuous problem: its energy is at or
//! above the continuous optimum and converges to it as N grows. The free landing time is a
//! golden-section search over t_f outside the conic solves.

use super::{minimum_landing_time, minimum_landing_time_from};
use crate::error::{Error, Result};
use crate::profiles::Descent;
use crate::vehicle::Vehicle;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSolver, IPSolver, SolverStatus,
    SupportedConeT::{NonnegativeConeT, PowerConeT, ZeroConeT},
};

/// The solution of one transcription.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvexSolution {
    /// Landing time t_f \[s\].
    pub t_land: f64,
    /// Thrust \[N\] held on each of the N intervals.
    pub thrust: Vec<f64>,
    /// Energy \[J\] of that thrust: P_max d sum u_k^(3/2), exact for the held thrust.
    pub energy: f64,
    /// Primal objective \[J\] at the solver's solution.
    pub primal: f64,
    /// Dual objective \[J\]: a lower bound on the transcription's optimum.
    pub dual: f64,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl ConvexSolution {
    /// The duality gap |primal - dual| \[J\]: the certificate that the energy is optimal for the
    /// transcription up to this much.
    pub fn duality_gap(&self) -> f64 {
        (self.primal - self.dual).abs()
    }
}

/// The largest relative duality gap |primal - dual| / primal of an accepted solution.
pub const MAX_RELATIVE_GAP: f64 = 1e-6;

/// The fewest and most intervals a transcription may use.
pub const INTERVALS: std::ops::RangeInclusive<usize> = 10..=20_000;

/// Solves the transcription with `intervals` pieces for the landing time `t_land` \[s\] and a
/// touchdown speed at most `v_touchdown` [m/s], from rest.
pub fn solve_fixed(
    vehicle: &Vehicle,
    descent: Descent,
    t_land: f64,
    v_touchdown: f64,
    intervals: usize,
) -> Result<ConvexSolution> {
    solve_fixed_from(vehicle, descent, 0.0, t_land, v_touchdown, intervals)
}

/// [`solve_fixed`] from vertical velocity `v0` [m/s] at the start (the check of
/// [`super::EnergyOptimal::from_state`]).
pub fn solve_fixed_from(
    vehicle: &Vehicle,
    descent: Descent,
    v0: f64,
    t_land: f64,
    v_touchdown: f64,
    intervals: usize,
) -> Result<ConvexSolution> {
    let vehicle = vehicle.validated()?;
    let descent = descent.validated()?;
    let h = descent.height();
    if !INTERVALS.contains(&intervals) {
        return Err(Error::range(
            "intervals",
            intervals as f64,
            format!("must be in {}..={}", INTERVALS.start(), INTERVALS.end()),
        ));
    }
    if !(v_touchdown.is_finite() && v_touchdown >= 0.0) {
        return Err(Error::range("v_touchdown", v_touchdown, "must be finite and >= 0 m/s"));
    }
    if !v0.is_finite() {
        return Err(Error::range("v0", v0, "must be finite (m/s)"));
    }
    let t_min = minimum_landing_time_from(&vehicle, h, v0, v_touchdown);
    if !(t_land.is_finite() && t_land > t_min && t_land <= super::super::MAX_DURATION) {
        return Err(Error::range(
            "t_land",
            t_land,
            format!("must be finite, > the minimum time {t_min} s and <= a day"),
        ));
    }
    let n = intervals;
    let d = t_land / n as f64;
    let a_max = vehicle.accel_max();
    let g = vehicle.g;
    let p_max = vehicle.power_at_omega(vehicle.omega_max);
    let u_min = vehicle.thrust_min() / vehicle.thrust_max();
    // Variables: u_0..u_{N-1}, s_0..s_{N-1}, v_0..v_N, z_0..z_N.
    let (iu, is, iv, iz) = (0, n, 2 * n, 3 * n + 1);
    let nvar = 4 * n + 2;
    let (mut rows, mut cols, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut row = 0;
    let mut put = |r: usize, c: usize, x: f64| {
        rows.push(r);
        cols.push(c);
        vals.push(x);
    };
    // Zero cone: the dynamics and the boundary values.
    for k in 0..n {
        put(row, iv + k + 1, 1.0);
        put(row, iv + k, -1.0);
        put(row, iu + k, -a_max * d);
        b.push(-g * d);
        row += 1;
        put(row, iz + k + 1, 1.0);
        put(row, iz + k, -1.0);
        put(row, iv + k, -d);
        put(row, iu + k, -0.5 * a_max * d * d);
        b.push(-0.5 * g * d * d);
        row += 1;
    }
    for (c, x) in [(iv, v0), (iz, h), (iz + n, 0.0)] {
        put(row, c, 1.0);
        b.push(x);
        row += 1;
    }
    let zeros = row;
    // Nonnegative cone (b - A x >= 0): thrust limits, z_k >= 0, -v_td <= v_N <= 0.
    for k in 0..n {
        put(row, iu + k, 1.0);
        b.push(1.0);
        put(row + 1, iu + k, -1.0);
        b.push(-u_min);
        row += 2;
    }
    for k in 1..n {
        put(row, iz + k, -1.0);
        b.push(0.0);
        row += 1;
    }
    put(row, iv + n, 1.0);
    b.push(0.0);
    put(row + 1, iv + n, -1.0);
    b.push(v_touchdown);
    row += 2;
    let nonneg = row - zeros;
    // Power cones (s_k, 1, u_k).
    for k in 0..n {
        put(row, is + k, -1.0);
        b.push(0.0);
        b.push(1.0);
        put(row + 2, iu + k, -1.0);
        b.push(0.0);
        row += 3;
    }
    let a = CscMatrix::new_from_triplets(row, nvar, rows, cols, vals);
    let p = CscMatrix::zeros((nvar, nvar));
    let mut q = vec![0.0; nvar];
    q[is..is + n].iter_mut().for_each(|x| *x = p_max * d);
    let mut cones = vec![ZeroConeT(zeros), NonnegativeConeT(nonneg)];
    cones.extend((0..n).map(|_| PowerConeT(2.0 / 3.0)));
    let settings = DefaultSettings {
        verbose: std::env::var_os("CLARABEL_VERBOSE").is_some(),
        max_iter: 200,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| Error::Infeasible(format!("energy_optimal transcription: {e:?}")))?;
    solver.solve();
    let s = &solver.solution;
    // Near the free-fall arcs (u = 0, the cone's apex) clarabel may stop a few 1e-8 short of
    // its default 1e-8 gap and report AlmostSolved; such a solution is kept when its measured
    // gap is within MAX_RELATIVE_GAP, and the gap is reported either way.
    let gap_ok = (s.obj_val - s.obj_val_dual).abs() <= MAX_RELATIVE_GAP * s.obj_val.abs();
    if !(s.status == SolverStatus::Solved || (s.status == SolverStatus::AlmostSolved && gap_ok)) {
        return Err(Error::Infeasible(format!(
            "energy_optimal transcription: clarabel stopped with {:?} for t_land = {t_land} s",
            s.status
        )));
    }
    let u: Vec<f64> = s.x[iu..iu + n].iter().map(|u| u.clamp(u_min, 1.0)).collect();
    Ok(ConvexSolution {
        t_land,
        energy: p_max * d * u.iter().map(|u| u.powf(1.5)).sum::<f64>(),
        thrust: u.iter().map(|u| u * vehicle.thrust_max()).collect(),
        primal: s.obj_val,
        dual: s.obj_val_dual,
        iterations: s.iterations,
    })
}

/// The free landing time: a golden-section search of [`solve_fixed`]'s energy over t_f in
/// (t_min, 3 t_min], stopped when the bracket is `1e-6` t_min wide.
pub fn solve_free(vehicle: &Vehicle, descent: Descent, v_touchdown: f64, intervals: usize) -> Result<ConvexSolution> {
    let t_min = minimum_landing_time(&vehicle.validated()?, descent.validated()?.height(), v_touchdown);
    golden_section(t_min, |t| solve_fixed(vehicle, descent, t, v_touchdown, intervals))
}

/// [`solve_free`] from vertical velocity `v0` [m/s].
pub fn solve_free_from(
    vehicle: &Vehicle,
    descent: Descent,
    v0: f64,
    v_touchdown: f64,
    intervals: usize,
) -> Result<ConvexSolution> {
    let t_min = minimum_landing_time_from(&vehicle.validated()?, descent.validated()?.height(), v0, v_touchdown);
    golden_section(t_min, |t| {
        solve_fixed_from(vehicle, descent, v0, t, v_touchdown, intervals)
    })
}

/// The least energy of `energy` over t_f in (t_min, 3 t_min], by golden-section search until
/// the bracket is `1e-6` t_min wide.
fn golden_section(t_min: f64, energy: impl Fn(f64) -> Result<ConvexSolution>) -> Result<ConvexSolution> {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut a, mut b) = (t_min * (1.0 + 1e-6), 3.0 * t_min);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (energy(c)?, energy(d)?);
    while b - a > 1e-6 * t_min {
        if fc.energy < fd.energy {
            b = d;
            (d, fd) = (c, fc);
            c = b - r * (b - a);
            fc = energy(c)?;
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + r * (b - a);
            fd = energy(d)?;
        }
    }
    Ok(if fc.energy < fd.energy { fc } else { fd })
}
