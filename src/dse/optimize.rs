//! The sweep's question — the best design under the budgets — as an integer linear program
//! (good_lp with the pure-Rust microlp solver).
//!
//! Formulation. The engine parameters (every axis but the part and speed grade) interact
//! through products (multipliers = units × filters × K² × lanes, cycles = passes × stream
//! cycles, memory depth × width), so they enter as one binary y_e per joint option e, whose
//! coefficients — resources per device family, latency, clock — come from the same
//! estimator and timing model as the sweep: the products are linearized exactly. The part
//! is a second one-hot x_p. They are linked per part by big-M constraints,
//!   Σ_e r_{e,f(p),k} y_e ≤ L_{p,k} + M_{p,k} (1 − x_p)   for every resource k,
//!   Σ_e clk_e·[e uses the primitive] y_e ≤ fmax_{p} + M (1 − x_p)   for DSP, BRAM, URAM,
//! and a resource objective that depends on the part's family uses w_{e,f} ≥ y_e + x_f − 1
//! (McCormick, exact under minimization). Latency and throughput constraints do not
//! depend on the part and are applied to the y_e directly. Options dominated in every
//! coefficient by another option are removed first: this cannot change the optimum.

use super::params::Value;
use super::record::{self, Record};
use super::spec::{Metric, Objective, SweepSpec};
use crate::arch::Plan;
use crate::config::DesignPoint;
use crate::device::{Family, Part, SpeedGrade};
use crate::error::{Error, Result};
use crate::estimate::estimate;
use crate::resources::{Kind, Resources};
use good_lp::{variable, Expression, ProblemVariables, Solution, SolverModel, Variable};
use serde::Serialize;

/// Largest number of engine options the ILP takes.
pub const MAX_OPTIONS: u64 = 2_000_000;

/// A (part, speed grade) the design may go on, with its limits.
#[derive(Debug, Clone)]
struct Site {
    part: Part,
    grade: SpeedGrade,
    /// Value index per part / speed-grade axis, to rebuild the sweep index.
    digits: Vec<(usize, usize)>,
    limits: Resources,
}

/// One joint option of the engine parameters.
#[derive(Debug, Clone)]
struct Opt {
    /// Value index per engine axis.
    digits: Vec<(usize, usize)>,
    latency_ms: f64,
    cycles: f64,
    fps: f64,
    clock: f64,
    /// Accuracy of the option's arithmetic (NaN unless the sweep validates).
    max_f: f64,
    agreement: f64,
    /// Resources per family (in `families` order).
    res: Vec<Resources>,
}

impl Opt {
    fn metric(&self, m: Metric, f: usize) -> f64 {
        match m {
            Metric::LatencyMs => self.latency_ms,
            Metric::Fps => self.fps,
            Metric::Cycles => self.cycles,
            Metric::Lut => self.res[f].lut,
            Metric::Ff => self.res[f].ff,
            Metric::Dsp => self.res[f].dsp,
            Metric::Bram36 => self.res[f].bram36,
            Metric::Uram => self.res[f].uram,
            Metric::MaxF => self.max_f,
            Metric::Agreement => self.agreement,
        }
    }

    /// The coefficients the ILP sees (smaller is better in each), for the dominance filter.
    fn coefficients(&self, o: &Objective) -> Vec<f64> {
        let mut v = Vec::with_capacity(self.res.len() * 5 + 5);
        for r in &self.res {
            for k in Kind::ALL {
                v.push(r.get(k));
            }
            v.push(if r.dsp > 0.0 { self.clock } else { 0.0 });
            v.push(if r.bram36 > 0.0 { self.clock } else { 0.0 });
            v.push(if r.uram > 0.0 { self.clock } else { 0.0 });
        }
        v.push(self.latency_ms);
        for f in 0..self.res.len() {
            let x = self.metric(o.metric, f);
            v.push(if o.maximize { -x } else { x });
        }
        v
    }
}

/// A constraint class, for the report of what binds.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Binding {
    pub constraint: String,
    /// The objective's optimum with this constraint dropped (None: still infeasible).
    pub relaxed_optimum: Option<f64>,
    /// For an infeasible space: the least any design needs of this resource against its
    /// limit (over every option and part), when even that is over the limit.
    pub least_needed: Option<(f64, f64)>,
}

/// What `optimize` found.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    pub objective: String,
    pub space_points: u64,
    pub options: usize,
    pub options_valid: usize,
    pub options_after_dominance: usize,
    pub sites: Vec<String>,
    pub variables: usize,
    pub constraints: usize,
    pub solve_seconds: f64,
    /// The optimum's index in the sweep's space, its value and its figures.
    pub best: Option<(u64, f64)>,
    #[serde(skip)]
    pub record: Option<Record>,
    /// Constraints whose removal changes the answer (improves the optimum, or makes an
    /// infeasible space feasible).
    pub binding: Vec<Binding>,
}

/// Which constraint classes a solve applies.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Drop {
    None,
    Resource(Kind),
    Clock,
}

struct Problem<'a> {
    spec: &'a SweepSpec,
    objective: Objective,
    families: Vec<Family>,
    sites: Vec<Site>,
    opts: Vec<Opt>,
}

fn axis_is_site(short: &str) -> bool {
    short == "part" || short == "speed_grade"
}

fn mixed_radix(spec: &SweepSpec, mut i: u64, which: &[usize]) -> Vec<(usize, usize)> {
    let mut out = vec![(0, 0); which.len()];
    for (slot, &a) in out.iter_mut().zip(which).rev() {
        let r = spec.axes[a].values.len() as u64;
        *slot = (a, (i % r) as usize);
        i /= r;
    }
    out
}

fn apply(spec: &SweepSpec, dp: &mut DesignPoint, digits: &[(usize, usize)]) {
    for &(a, v) in digits {
        spec.axes[a].param.apply(dp, &spec.axes[a].values[v]);
    }
}

impl<'a> Problem<'a> {
    fn build(spec: &'a SweepSpec, objective: Objective) -> Result<Problem<'a>> {
        let site_axes: Vec<usize> = (0..spec.axes.len())
            .filter(|&a| axis_is_site(spec.axes[a].param.short))
            .collect();
        let engine_axes: Vec<usize> = (0..spec.axes.len())
            .filter(|&a| !axis_is_site(spec.axes[a].param.short))
            .collect();
        let n_sites: u64 = site_axes
            .iter()
            .map(|&a| spec.axes[a].values.len() as u64)
            .product();
        let n_opts: u64 = engine_axes
            .iter()
            .map(|&a| spec.axes[a].values.len() as u64)
            .product();
        if n_opts > MAX_OPTIONS {
            return Err(Error::input(
                &spec.file,
                format!("{n_opts} joint engine options exceed the optimizer's limit of {MAX_OPTIONS}; narrow an axis"),
            ));
        }
        let budget = &spec.base.target.budget_pct;
        let mut sites = Vec::new();
        for s in 0..n_sites {
            let digits = mixed_radix(spec, s, &site_axes);
            let mut dp = spec.base.clone();
            apply(spec, &mut dp, &digits);
            let Ok(part) = dp.target.part() else {
                continue;
            };
            let Some(grade) = part.grade(&dp.target.speed_grade).cloned() else {
                continue;
            };
            let cap = part.capacity();
            sites.push(Site {
                limits: budget.limits(&cap),
                part,
                grade,
                digits,
            });
        }
        let mut families: Vec<Family> = Vec::new();
        for s in &sites {
            if !families.contains(&s.part.family) {
                families.push(s.part.family);
            }
        }
        let reps: Vec<&Part> = families
            .iter()
            .map(|f| {
                &sites
                    .iter()
                    .find(|s| s.part.family == *f)
                    .expect("family has a site")
                    .part
            })
            .collect();
        let mut opts = Vec::new();
        let mut acc = if spec.needs_accuracy() || objective.metric.is_accuracy() {
            Some(super::accuracy::Cache::new(super::accuracy::options(
                spec,
            )?)?)
        } else {
            None
        };
        if let Some(first) = sites.first() {
            let c = &spec.constraints;
            for e in 0..n_opts {
                let digits = mixed_radix(spec, e, &engine_axes);
                let mut dp = spec.base.clone();
                apply(spec, &mut dp, &first.digits);
                apply(spec, &mut dp, &digits);
                if dp.validate().is_err() {
                    continue;
                }
                let plan = Plan::new(&dp);
                let t = crate::evaluate::timing(&plan);
                // Part-independent constraints are applied here, exactly.
                if c.max_latency_ms.is_some_and(|m| t.latency_ms > m)
                    || c.min_fps.is_some_and(|m| t.fps < m)
                {
                    continue;
                }
                let (mut max_f, mut agreement) = (f64::NAN, f64::NAN);
                if let Some(cache) = acc.as_mut() {
                    let a = cache.get(&dp)?;
                    (max_f, agreement) = (a.max_f_fixed, a.agreement);
                    // Accuracy constraints do not depend on the part either.
                    if c.min_max_f.is_some_and(|m| max_f.is_nan() || max_f < m)
                        || c.min_agreement.is_some_and(|m| agreement < m)
                    {
                        continue;
                    }
                }
                let res = reps.iter().map(|p| estimate(&plan, p).total).collect();
                opts.push(Opt {
                    digits,
                    latency_ms: t.latency_ms,
                    cycles: t.cycles as f64,
                    fps: t.fps,
                    clock: plan.clock_mhz,
                    max_f,
                    agreement,
                    res,
                });
            }
        }
        Ok(Problem {
            spec,
            objective,
            families,
            sites,
            opts,
        })
    }

    /// Removes options dominated in every coefficient (ties keep the first).
    fn prune(&mut self) {
        let keys: Vec<Vec<f64>> = self
            .opts
            .iter()
            .map(|o| o.coefficients(&self.objective))
            .collect();
        let mut order: Vec<usize> = (0..keys.len()).collect();
        // Sorting by the sum puts every dominator before what it dominates.
        let sums: Vec<f64> = keys.iter().map(|k| k.iter().sum()).collect();
        order.sort_by(|&a, &b| sums[a].total_cmp(&sums[b]).then(a.cmp(&b)));
        let mut kept: Vec<usize> = Vec::new();
        for &i in &order {
            let dominated = kept
                .iter()
                .any(|&j| keys[j].iter().zip(&keys[i]).all(|(a, b)| a <= b));
            if !dominated {
                kept.push(i);
            }
        }
        kept.sort_unstable();
        let mut it = kept.into_iter().peekable();
        let mut idx = 0;
        self.opts.retain(|_| {
            let keep = it.peek() == Some(&idx);
            if keep {
                it.next();
            }
            idx += 1;
            keep
        });
    }

    fn family_of(&self, s: &Site) -> usize {
        self.families
            .iter()
            .position(|f| *f == s.part.family)
            .expect("known family")
    }

    /// Solves with one constraint class dropped; returns (option, site, value, vars, constraints).
    fn solve(&self, drop: Drop) -> Option<(usize, usize, f64, usize, usize)> {
        let (opts, sites) = (&self.opts, &self.sites);
        if opts.is_empty() || sites.is_empty() {
            return None;
        }
        // Options failing a latency or throughput constraint were removed when the problem
        // was built; to drop one of those, the caller builds the problem without it.
        let mut vars = ProblemVariables::new();
        let y: Vec<Variable> = opts.iter().map(|_| vars.add(variable().binary())).collect();
        let x: Vec<Variable> = sites
            .iter()
            .map(|_| vars.add(variable().binary()))
            .collect();
        let o = self.objective;
        let sign = if o.maximize { -1.0 } else { 1.0 };
        let part_dependent = !matches!(
            o.metric,
            Metric::LatencyMs | Metric::Fps | Metric::Cycles | Metric::MaxF | Metric::Agreement
        );
        let mut objective = Expression::from(0.0);
        let mut n_vars = y.len() + x.len();
        if !part_dependent || self.families.len() == 1 {
            for (e, v) in opts.iter().zip(&y) {
                objective += sign * e.metric(o.metric, 0) * *v;
            }
        }
        let mut w_terms: Vec<(usize, usize, Variable)> = Vec::new();
        if part_dependent && self.families.len() > 1 {
            for (ei, opt) in opts.iter().enumerate() {
                for f in 0..self.families.len() {
                    let w = vars.add(variable().min(0.0).max(1.0));
                    n_vars += 1;
                    objective += sign * opt.metric(o.metric, f) * w;
                    w_terms.push((ei, f, w));
                }
            }
        }
        let mut model = vars.minimise(objective).using(good_lp::microlp);
        let mut n_cons = 0usize;
        let ysum: Expression = y.iter().copied().sum();
        model.add_constraint(ysum.eq(1.0));
        let xsum: Expression = x.iter().copied().sum();
        model.add_constraint(xsum.eq(1.0));
        n_cons += 2;
        for (ei, f, w) in &w_terms {
            let xf: Expression = sites
                .iter()
                .zip(&x)
                .filter(|(s, _)| self.family_of(s) == *f)
                .map(|(_, v)| *v)
                .sum();
            model.add_constraint((Expression::from(*w) - y[*ei] - xf).geq(-1.0));
            n_cons += 1;
        }
        for (si, s) in sites.iter().enumerate() {
            let f = self.family_of(s);
            for k in Kind::ALL {
                if drop == Drop::Resource(k) {
                    continue;
                }
                let lim = s.limits.get(k);
                let big = opts.iter().map(|e| e.res[f].get(k)).fold(0.0, f64::max) - lim;
                if big <= 0.0 {
                    continue; // no option can break this limit
                }
                let used: Expression = opts.iter().zip(&y).map(|(e, v)| e.res[f].get(k) * *v).sum();
                model.add_constraint((used + big * x[si]).leq(lim + big));
                n_cons += 1;
            }
            if drop != Drop::Clock {
                let g = &s.grade;
                let limits = [
                    (Kind::Dsp, Some(g.dsp_fmax_mhz)),
                    (Kind::Bram36, Some(g.bram_fmax_mhz)),
                    (Kind::Uram, g.uram_fmax_mhz),
                ];
                for (k, fmax) in limits {
                    let Some(fmax) = fmax else { continue };
                    let q = |e: &Opt| if e.res[f].get(k) > 0.0 { e.clock } else { 0.0 };
                    let big = opts.iter().map(q).fold(0.0, f64::max) - fmax;
                    if big <= 0.0 {
                        continue;
                    }
                    let used: Expression = opts.iter().zip(&y).map(|(e, v)| q(e) * *v).sum();
                    model.add_constraint((used + big * x[si]).leq(fmax + big));
                    n_cons += 1;
                }
            }
        }
        let sol = model.solve().ok()?;
        let pick = |vs: &[Variable]| {
            (0..vs.len())
                .max_by(|&a, &b| sol.value(vs[a]).total_cmp(&sol.value(vs[b])))
                .expect("non-empty")
        };
        let (ei, si) = (pick(&y), pick(&x));
        let f = self.family_of(&sites[si]);
        Some((ei, si, opts[ei].metric(o.metric, f), n_vars, n_cons))
    }

    /// The least of resource `k` any option needs on any site, with that site's limit,
    /// when it is over the limit everywhere (so this budget alone rules the space out).
    fn least_needed(&self, k: Kind) -> Option<(f64, f64)> {
        let mut best: Option<(f64, f64, f64)> = None; // (ratio, need, limit)
        for s in &self.sites {
            let f = self.family_of(s);
            let lim = s.limits.get(k);
            for e in &self.opts {
                let need = e.res[f].get(k);
                let ratio = if lim > 0.0 {
                    need / lim
                } else if need > 0.0 {
                    f64::INFINITY
                } else {
                    0.0
                };
                if best.is_none_or(|b| ratio < b.0) {
                    best = Some((ratio, need, lim));
                }
            }
        }
        best.filter(|b| b.0 > 1.0 + 1e-12).map(|b| (b.1, b.2))
    }

    /// The sweep index of (option, site).
    fn index(&self, ei: usize, si: usize) -> u64 {
        let mut digits = vec![0usize; self.spec.axes.len()];
        for &(a, v) in self.opts[ei].digits.iter().chain(&self.sites[si].digits) {
            digits[a] = v;
        }
        digits
            .iter()
            .zip(&self.spec.axes)
            .fold(0u64, |acc, (&d, a)| acc * a.values.len() as u64 + d as u64)
    }
}

/// Runs the optimizer on a sweep file's space for `objective` (default: its first).
pub fn optimize(spec: &SweepSpec, objective: Option<Objective>) -> Result<Outcome> {
    let objective = objective.unwrap_or(spec.objectives[0]);
    let start = std::time::Instant::now();
    let mut p = Problem::build(spec, objective)?;
    let options = spec
        .axes
        .iter()
        .filter(|a| !axis_is_site(a.param.short))
        .map(|a| a.values.len())
        .product::<usize>();
    let options_valid = p.opts.len();
    p.prune();
    let solved = p.solve(Drop::None);
    let solve_seconds = start.elapsed().as_secs_f64();
    let best = solved.map(|r| (p.index(r.0, r.1), r.2));

    // What binds: drop each constraint class in turn and see what changes.
    let mut binding = Vec::new();
    for k in Kind::ALL {
        let r = p.solve(Drop::Resource(k)).map(|r| r.2);
        let changes = match (best, r) {
            (None, Some(_)) => true,
            (Some((_, v)), Some(rv)) => {
                if objective.maximize {
                    rv > v + 1e-9 * v.abs()
                } else {
                    rv < v - 1e-9 * v.abs()
                }
            }
            _ => false,
        };
        let least = if best.is_none() {
            p.least_needed(k)
        } else {
            None
        };
        if changes || least.is_some() {
            binding.push(Binding {
                constraint: format!("budget_pct.{}", k.key()),
                relaxed_optimum: r,
                least_needed: least,
            });
        }
    }
    let clock = p.solve(Drop::Clock).map(|r| r.2);
    if match (best, clock) {
        (None, Some(_)) => true,
        (Some((_, v)), Some(c)) => (c - v).abs() > 1e-9 * v.abs(),
        _ => false,
    } {
        binding.push(Binding {
            constraint: "clock vs fmax".into(),
            relaxed_optimum: clock,
            least_needed: None,
        });
    }
    for (name, set) in [
        (
            "constraints.max_latency_ms",
            spec.constraints.max_latency_ms.is_some(),
        ),
        ("constraints.min_fps", spec.constraints.min_fps.is_some()),
    ] {
        if !set {
            continue;
        }
        let mut relaxed = spec.clone();
        if name.ends_with("max_latency_ms") {
            relaxed.constraints.max_latency_ms = None;
        } else {
            relaxed.constraints.min_fps = None;
        }
        let mut q = Problem::build(&relaxed, objective)?;
        q.prune();
        let r = q.solve(Drop::None).map(|r| r.2);
        let changes = match (best, r) {
            (None, Some(_)) => true,
            (Some((_, v)), Some(rv)) => {
                (rv - v).abs() > 1e-9 * v.abs().max(1e-12)
                    && if objective.maximize { rv > v } else { rv < v }
            }
            _ => false,
        };
        if changes {
            binding.push(Binding {
                constraint: name.into(),
                relaxed_optimum: r,
                least_needed: None,
            });
        }
    }
    let (variables, constraints) = solved.map_or((0, 0), |r| (r.3, r.4));
    let record = best.map(|(i, _)| {
        let dp = record::point_at(spec, i);
        record::evaluate_point(&dp, i, &spec.constraints)
    });
    Ok(Outcome {
        objective: objective.describe(),
        space_points: spec.count().min(u64::MAX as u128) as u64,
        options,
        options_valid,
        options_after_dominance: p.opts.len(),
        sites: p
            .sites
            .iter()
            .map(|s| format!("{} {}", s.part.name, s.grade.grade))
            .collect(),
        variables,
        constraints,
        solve_seconds,
        best,
        record,
        binding,
    })
}

/// Parses `--objective` ("latency_ms", "max:fps", "min:dsp").
pub fn parse_objective(s: &str) -> Option<Objective> {
    let (dir, m) = match s.split_once(':') {
        Some((d, m)) => (Some(d), m),
        None => (None, s),
    };
    let metric = Metric::parse(m)?;
    let maximize = match dir {
        Some("max") => true,
        Some("min") => false,
        Some(_) => return None,
        None => metric == Metric::Fps,
    };
    Some(Objective { metric, maximize })
}

/// The values of an index's axes, for printing.
pub fn describe(spec: &SweepSpec, index: u64) -> Vec<(String, Value)> {
    spec.axes
        .iter()
        .zip(super::space::decode(spec, index))
        .map(|(a, v)| (a.param.short.to_string(), a.values[v].clone()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn spec(body: &str) -> SweepSpec {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs");
        SweepSpec::parse(
            &format!("base = \"paper_xcku115.toml\"\n{body}"),
            "t.toml",
            &dir,
        )
        .unwrap()
    }

    /// The exhaustive answer: the best feasible value of the objective.
    fn exhaustive(s: &SweepSpec, o: Objective) -> Option<f64> {
        (0..s.count() as u64)
            .filter_map(|i| record::evaluate(s, i).ok())
            .filter(|r| r.feasible())
            .map(|r| r.metric(o.metric))
            .fold(None, |b: Option<f64>, v| {
                Some(match b {
                    None => v,
                    Some(b) => {
                        if o.maximize {
                            b.max(v)
                        } else {
                            b.min(v)
                        }
                    }
                })
            })
    }

    #[test]
    fn optimum_equals_the_exhaustive_sweep() {
        let s = spec(
            "[axes]\nconv_units = [8, 16, 32, 64]\nfilters_per_unit = [1, 2, 4, 8]\npixels_per_cycle = [1, 2]\n\
             clock_mhz = [250, 400, 600]\ndata_bits = [8, 16]\nkernel = [3, 4, 5]\n\
             part = [\"xc7z045\", \"xcku040\", \"xczu7ev\", \"xcku115\"]\n\
             [budget_pct]\ndsp = 90.0\nbram36 = 90.0\n[constraints]\nmax_latency_ms = 60.0\n",
        );
        for m in ["latency_ms", "dsp", "bram36", "lut", "max:fps"] {
            let o = parse_objective(m).unwrap();
            let got = optimize(&s, Some(o)).unwrap();
            let want = exhaustive(&s, o);
            let got_v = got.record.map(|r| r.metric(o.metric));
            match (got_v, want) {
                (Some(a), Some(b)) => assert!(
                    (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                    "{m}: ilp {a} vs sweep {b}"
                ),
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{m}"),
            }
            assert!(got.record.unwrap().feasible(), "{m}");
        }
    }

    #[test]
    fn infeasible_space_names_the_binding_budget() {
        let s = spec("[axes]\nconv_units = [32, 64]\npart = [\"xc7z020\"]\n[constraints]\nmax_latency_ms = 40.0\n");
        let o = optimize(&s, None).unwrap();
        assert!(o.best.is_none());
        let names: Vec<&str> = o.binding.iter().map(|b| b.constraint.as_str()).collect();
        assert!(
            names.contains(&"budget_pct.bram36") || names.contains(&"budget_pct.dsp"),
            "{names:?}"
        );
    }
}
