//! The stance-force QP of eq 6, solved with clarabel.
//!
//! minimise (A f - b)ᵀ S (A f - b) + α fᵀ W f + β (f - f_prev)ᵀ U (f - f_prev)
//! over the forces of the stance feet only (a swing foot's force is zero, so
//! its variables are eliminated, not constrained), subject to the friction
//! pyramid |fx|, |fy| <= mu fz and the normal-force bounds, and, where the
//! request gives them, each stance joint's torque within what its motor gives
//! at its current speed (`bound_model::motor`): lo <= (-Jᵀ Rᵀ f)_j <= hi.
//! A = [I ...; [r_i]x ...] with r_i the foot minus the CoM (world),
//! b = [m (a_des - g); R I_b Rᵀ alpha_des].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// What the QP is asked for.
#[derive(Debug, Clone)]
pub struct ForceRequest {
    pub stance: [bool; 4],
    /// Foot minus CoM, world frame, m.
    pub r_foot_m: [Vector3<f64>; 4],
    /// Desired net force and torque about the CoM (b), world frame.
    pub wrench: [f64; 6],
    /// Forces of the previous solution, for the smoothing term.
    pub f_prev: [Vector3<f64>; 4],
    /// Per foot, the joint torques its force makes and what the joints can give; `None`:
    /// no torque rows for that foot.
    pub torques: [Option<FootTorques>; 4],
}

/// The joint torques of one foot's force, τ = M f (f the ground's force on the foot,
/// world frame, N; τ hip, thigh, calf, N·m: M = -Jᵀ Rᵀ), and each joint's range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootTorques {
    pub tau_per_f: Matrix3<f64>,
    /// (lowest, highest) torque of each joint, N·m.
    pub range_nm: [(f64, f64); 3],
}

/// Weights and bounds (from `[planner]`).
#[derive(Debug, Clone)]
pub struct QpWeights {
    pub s: [f64; 6],
    pub w: [f64; 3],
    pub u: f64,
    pub alpha: f64,
    pub beta: f64,
    pub mu: f64,
    pub min_fz_n: f64,
    /// 0: no upper bound.
    pub max_fz_n: f64,
}

/// The QP in standard form: minimise ½ xᵀ P x + qᵀ x subject to G x <= h.
#[derive(Debug, Clone)]
pub struct Qp {
    /// Which foot each triple of variables belongs to.
    pub feet: Vec<usize>,
    pub p: DMatrix<f64>,
    pub q: DVector<f64>,
    pub g: DMatrix<f64>,
    pub h: DVector<f64>,
}

/// How a solve went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpOutcome {
    Solved,
    /// The constraints admit no force (e.g. contradictory bounds).
    Infeasible,
    /// The solver stopped without a solution.
    Failed,
    /// No foot in stance.
    NoStance,
}

#[derive(Debug, Clone)]
pub struct QpSolution {
    pub outcome: QpOutcome,
    pub f: [Vector3<f64>; 4],
    pub iterations: u32,
}

fn skew(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -r.z, r.y, r.z, 0.0, -r.x, -r.y, r.x, 0.0)
}

impl Qp {
    /// Builds the QP of a request.
    pub fn build(req: &ForceRequest, wt: &QpWeights) -> Qp {
        let feet: Vec<usize> = (0..4).filter(|&i| req.stance[i]).collect();
        let n = 3 * feet.len();
        let mut a = DMatrix::zeros(6, n);
        for (k, &i) in feet.iter().enumerate() {
            a.view_mut((0, 3 * k), (3, 3)).copy_from(&Matrix3::identity());
            a.view_mut((3, 3 * k), (3, 3)).copy_from(&skew(&req.r_foot_m[i]));
        }
        let s = DMatrix::from_diagonal(&DVector::from_column_slice(&wt.s));
        let b = DVector::from_column_slice(&req.wrench);
        let wdiag = DVector::from_fn(n, |r, _| wt.w[r % 3]);
        let f_prev = DVector::from_fn(n, |r, _| req.f_prev[feet[r / 3]][r % 3]);
        let ast = a.transpose() * &s;
        let p = 2.0
            * (&ast * &a + DMatrix::from_diagonal(&(wdiag * wt.alpha)) + DMatrix::identity(n, n) * (wt.beta * wt.u));
        let q = -2.0 * (&ast * b + f_prev * (wt.beta * wt.u));
        // |fx| <= mu fz already implies fz >= 0: the row is only needed for a positive minimum.
        let min_row = wt.min_fz_n > 0.0;
        let force_rows = 4 + usize::from(min_row) + usize::from(wt.max_fz_n > 0.0);
        let rows = |i: usize| force_rows + if req.torques[i].is_some() { 6 } else { 0 };
        let total: usize = feet.iter().map(|&i| rows(i)).sum();
        let mut g = DMatrix::zeros(total, n);
        let mut h = DVector::zeros(total);
        let mut r = 0;
        for (k, &i) in feet.iter().enumerate() {
            let c = 3 * k;
            for (j, (ax, sign)) in [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0)].into_iter().enumerate() {
                g[(r + j, c + ax)] = sign;
                g[(r + j, c + 2)] = -wt.mu;
            }
            let mut row = r + 4;
            if min_row {
                g[(row, c + 2)] = -1.0;
                h[row] = -wt.min_fz_n;
                row += 1;
            }
            if wt.max_fz_n > 0.0 {
                g[(row, c + 2)] = 1.0;
                h[row] = wt.max_fz_n;
                row += 1;
            }
            if let Some(t) = &req.torques[i] {
                for j in 0..3 {
                    let m = t.tau_per_f.row(j);
                    let (lo, hi) = t.range_nm[j];
                    for ax in 0..3 {
                        g[(row, c + ax)] = m[ax];
                        g[(row + 1, c + ax)] = -m[ax];
                    }
                    h[row] = hi;
                    h[row + 1] = -lo;
                    row += 2;
                }
            }
            r = row;
        }
        debug_assert_eq!(r, total);
        Qp { feet, p, q, g, h }
    }

    /// Forces per foot from a solution vector.
    pub fn forces(&self, x: &[f64]) -> [Vector3<f64>; 4] {
        let mut f = [Vector3::zeros(); 4];
        for (k, &i) in self.feet.iter().enumerate() {
            f[i] = Vector3::new(x[3 * k], x[3 * k + 1], x[3 * k + 2]);
        }
        f
    }

    fn trivial(&self) -> Option<QpSolution> {
        if self.feet.is_empty() {
            return Some(QpSolution { outcome: QpOutcome::NoStance, f: [Vector3::zeros(); 4], iterations: 0 });
        }
        if self.p.iter().chain(self.q.iter()).chain(self.g.iter()).chain(self.h.iter()).any(|x| !x.is_finite()) {
            return Some(QpSolution { outcome: QpOutcome::Failed, f: [Vector3::zeros(); 4], iterations: 0 });
        }
        None
    }

    /// Solves with a fresh clarabel solver.
    pub fn solve(&self) -> QpSolution {
        if let Some(s) = self.trivial() {
            return s;
        }
        let mut solver = self.new_solver();
        solver.solve();
        self.read(&solver)
    }

    fn new_solver(&self) -> DefaultSolver<f64> {
        DefaultSolver::new(
            &csc_upper_dense(&self.p),
            self.q.as_slice(),
            &csc(&self.g, false),
            self.h.as_slice(),
            &[NonnegativeConeT(self.h.len())],
            settings(),
        )
    }

    fn read(&self, solver: &DefaultSolver<f64>) -> QpSolution {
        let outcome = match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => QpOutcome::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpOutcome::Infeasible,
            _ => QpOutcome::Failed,
        };
        let f = if outcome == QpOutcome::Solved { self.forces(&solver.solution.x) } else { [Vector3::zeros(); 4] };
        QpSolution { outcome, f, iterations: solver.solution.iterations }
    }
}

/// clarabel settings for the force QP.
fn settings() -> clarabel::solver::DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(50)
        // 1e-7 (measured with bound bench qp, 10 000 instances): p99 36 us and within
        // 0.29 N of OSQP at 1e-9; 1e-6 was 1.0 N off, 1e-8 doubled the p99.
        .tol_gap_abs(1e-7)
        .tol_gap_rel(1e-7)
        .tol_feas(1e-7)
        // Measured on bounding instances (bound bench qp): the problem is small and
        // well scaled, and without equilibration the solver takes 4.7 iterations
        // on average instead of 9.5; iterative refinement costs more than it gives.
        .equilibrate_enable(false)
        .iterative_refinement_enable(false)
        .presolve_enable(false)
        .build()
        .expect("valid settings")
}

/// Solvers kept per stance set and constraint pattern: the problem's structure
/// only changes with them, so a solve updates P, q, G and h in place instead of
/// setting a solver up again.
#[derive(Default)]
pub struct QpSolver {
    cache: Vec<CachedSolver>,
}

/// At most this many solvers are kept (a stance set has one pattern without
/// torque rows and, with them, one unless a row's entry is exactly zero).
const MAX_CACHED_SOLVERS: usize = 32;

struct CachedSolver {
    feet: Vec<usize>,
    /// G as the solver has it, dense (the common case, no torque rows: equal every solve).
    g: DMatrix<f64>,
    /// G's sparsity pattern (CSC column pointers and row indices).
    colptr: Vec<usize>,
    rowval: Vec<usize>,
    h: DVector<f64>,
    solver: DefaultSolver<f64>,
}

impl QpSolver {
    pub fn solve(&mut self, qp: &Qp) -> QpSolution {
        if let Some(s) = qp.trivial() {
            return s;
        }
        let upper = upper_values(&qp.p);
        // Same G as a cached solver: nothing to update but P, q (and h). Else the same
        // pattern: G's values are updated in place. Else a new solver.
        let same = self.cache.iter().position(|c| c.feet == qp.feet && c.g == qp.g);
        let slot = same.or_else(|| {
            let g = csc(&qp.g, false);
            let i =
                self.cache.iter().position(|c| c.feet == qp.feet && c.colptr == g.colptr && c.rowval == g.rowval)?;
            let c = &mut self.cache[i];
            c.solver.update_A(&g.nzval).expect("presolve is off, the pattern is the same");
            c.g.clone_from(&qp.g);
            Some(i)
        });
        let cached = match slot {
            Some(i) => {
                let c = &mut self.cache[i];
                c.solver.update_P(&upper).expect("presolve is off, the pattern is fixed");
                c.solver.update_q(&qp.q.as_slice().to_vec()).expect("presolve is off");
                if c.h != qp.h {
                    c.solver.update_b(&qp.h.as_slice().to_vec()).expect("presolve is off");
                    c.h.clone_from(&qp.h);
                }
                c
            }
            None => {
                if self.cache.len() >= MAX_CACHED_SOLVERS {
                    self.cache.remove(0);
                }
                let g = csc(&qp.g, false);
                self.cache.push(CachedSolver {
                    feet: qp.feet.clone(),
                    g: qp.g.clone(),
                    colptr: g.colptr,
                    rowval: g.rowval,
                    h: qp.h.clone(),
                    solver: qp.new_solver(),
                });
                self.cache.last_mut().expect("just pushed")
            }
        };
        cached.solver.solve();
        qp.read(&cached.solver)
    }
}

/// The upper triangle of a square matrix, column by column (the CSC value order of `csc_upper_dense`).
fn upper_values(m: &DMatrix<f64>) -> Vec<f64> {
    let n = m.ncols();
    (0..n).flat_map(|c| (0..=c).map(move |r| (r, c))).map(|(r, c)| m[(r, c)]).collect()
}

/// The full upper triangle of a square matrix as CSC, zeros kept, so the pattern never changes.
fn csc_upper_dense(m: &DMatrix<f64>) -> CscMatrix<f64> {
    let n = m.ncols();
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for c in 0..n {
        rowval.extend(0..=c);
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, upper_values(m))
}

impl Qp {
    /// Solves the same problem with OSQP (tight tolerances, polished), the
    /// reference for tests and `bound bench qp`. Returns the forces per foot.
    pub fn solve_osqp(&self) -> Result<[Vector3<f64>; 4], String> {
        let to_osqp = |m: &DMatrix<f64>, upper: bool| {
            let c = csc(m, upper);
            osqp::CscMatrix {
                nrows: c.m,
                ncols: c.n,
                indptr: c.colptr.into(),
                indices: c.rowval.into(),
                data: c.nzval.into(),
            }
        };
        let lower = vec![f64::NEG_INFINITY; self.h.len()];
        let settings =
            osqp::Settings::default().verbose(false).eps_abs(1e-9).eps_rel(1e-9).polish(true).max_iter(20_000);
        let mut prob = osqp::Problem::new(
            to_osqp(&self.p, true),
            self.q.as_slice(),
            to_osqp(&self.g, false),
            &lower,
            self.h.as_slice(),
            &settings,
        )
        .map_err(|e| format!("OSQP setup failed: {e:?}"))?;
        match prob.solve() {
            osqp::Status::Solved(s) | osqp::Status::SolvedInaccurate(s) => Ok(self.forces(s.x())),
            other => Err(format!("OSQP did not solve: {other:?}")),
        }
    }
}

/// QP instances like the ones bounding makes, for tests and benchmarks:
/// front pair, rear pair or all four in stance, varied attitude, height,
/// footholds, commanded accelerations and previous forces. Deterministic.
pub mod instances {
    use super::ForceRequest;
    use crate::BodyModel;
    use nalgebra::{Rotation3, Vector3};

    /// SplitMix64, mapped to [-1, 1).
    pub struct Rng(pub u64);

    impl Rng {
        pub fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    /// The stance sets of a bound, cycled through by `request`.
    pub const STANCE_SETS: [[bool; 4]; 3] = [[true, true, false, false], [false, false, true, true], [true; 4]];

    /// `req` with torque rows for its stance feet: each leg's Jacobian in the stand pose, and
    /// what the A1's `linear` motor gives with each joint turning at up to ±15 rad/s.
    pub fn with_torque_rows(mut req: ForceRequest, robot: &bound_model::Robot, rng: &mut Rng) -> ForceRequest {
        use bound_model::motor::{torque_range_nm, ActuatorModel};
        for (i, leg) in bound_model::Leg::ALL.into_iter().enumerate() {
            if !req.stance[i] {
                continue;
            }
            let jac = robot.foot_jacobian(leg, bound_model::STAND_Q_RAD);
            let (effort, velocity) = (robot.leg_effort_nm(leg), robot.leg_limits_velocity_radps(leg));
            let range_nm = std::array::from_fn(|j| {
                torque_range_nm(ActuatorModel::Linear, 15.0 * rng.uniform(), effort[j] * 0.9, velocity[j])
            });
            req.torques[i] = Some(super::FootTorques { tau_per_f: -jac.transpose(), range_nm });
        }
        req
    }

    pub fn request(model: &BodyModel, rng: &mut Rng, stance: [bool; 4]) -> ForceRequest {
        let attitude = Rotation3::from_euler_angles(0.1 * rng.uniform(), 0.35 * rng.uniform(), 0.2 * rng.uniform());
        let height = 0.3 + 0.03 * rng.uniform();
        let com = Vector3::new(0.0, 0.0, height);
        let r_foot_m = std::array::from_fn(|i| {
            let body =
                model.feet_body_m[i] + Vector3::new(0.08 * rng.uniform(), 0.02 * rng.uniform(), 0.03 * rng.uniform());
            let mut foot = attitude * body + Vector3::new(0.0, 0.0, height);
            foot.z = 0.0;
            foot - com
        });
        let m = model.mass_kg;
        let acc = Vector3::new(3.0 * rng.uniform(), 1.0 * rng.uniform(), 6.0 + 8.0 * rng.uniform());
        let alpha = Vector3::new(10.0 * rng.uniform(), 60.0 * rng.uniform(), 10.0 * rng.uniform());
        let force = m * (acc + Vector3::new(0.0, 0.0, 9.81));
        let torque = attitude * model.inertia_kgm2 * attitude.transpose() * alpha;
        let f_prev = std::array::from_fn(|i| {
            if stance[i] {
                Vector3::new(5.0 * rng.uniform(), 2.0 * rng.uniform(), 60.0 + 30.0 * rng.uniform())
            } else {
                Vector3::zeros()
            }
        });
        ForceRequest {
            stance,
            r_foot_m,
            wrench: [force.x, force.y, force.z, torque.x, torque.y, torque.z],
            f_prev,
            torques: [None; 4],
        }
    }
}

/// Compressed sparse column form of a dense matrix (upper triangle only when `upper`).
pub fn csc(m: &DMatrix<f64>, upper: bool) -> CscMatrix<f64> {
    let (rows, cols) = m.shape();
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for c in 0..cols {
        for r in 0..rows {
            if (!upper || r <= c) && m[(r, c)] != 0.0 {
                rowval.push(r);
                nzval.push(m[(r, c)]);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}
