//! Memory placement as an integer program: each on-chip memory of a chosen design to
//! RAMB36E2, RAMB18E2, URAM288 or LUTRAM, minimizing the summed utilization of the part
//! while every resource stays within its budget.

use crate::arch::{ceil_div, MemoryRole, Plan};
use crate::config::Storage;
use crate::device::{Family, Part};
use crate::estimate::bram::{self, BRAM_SHAPES};
use crate::estimate::estimate;
use crate::resources::{Kind, Resources};
use good_lp::{variable, Expression, ProblemVariables, Solution, SolverModel, Variable};
use serde::Serialize;

/// A primitive a memory can be placed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    Bram36,
    Bram18,
    Uram,
    Lutram,
}

impl Target {
    pub fn name(self) -> &'static str {
        match self {
            Target::Bram36 => "RAMB36E2",
            Target::Bram18 => "RAMB18E2",
            Target::Uram => "URAM288",
            Target::Lutram => "LUTRAM",
        }
    }
}

/// Resources of `count` instances of depth × width on `t`.
pub fn cost(t: Target, count: u32, depth: u64, width: u32, family: Family) -> Resources {
    let per = match t {
        Target::Bram36 | Target::Bram18 => {
            let tiles = if t == Target::Bram36 { 1.0 } else { 0.5 };
            // The cheapest aspect ratio of that primitive (fewest primitives, then fewest banks).
            let (s, c, b) = BRAM_SHAPES
                .iter()
                .filter(|s| s.tiles == tiles)
                .map(|s| {
                    (
                        *s,
                        ceil_div(width as u64, s.width as u64),
                        ceil_div(depth, s.depth),
                    )
                })
                .min_by_key(|&(_, c, b)| (c * b, b))
                .expect("shapes of each primitive exist");
            Resources {
                bram36: (c * b) as f64 * s.tiles,
                lut: (width as u64 * bram::mux_luts_per_bit(b) + if b > 1 { b } else { 0 }) as f64,
                ff: if b > 1 { width as f64 } else { 0.0 },
                ..Resources::default()
            }
        }
        Target::Uram | Target::Lutram => {
            let storage = if t == Target::Uram {
                Storage::Uram
            } else {
                Storage::Lutram
            };
            let m = crate::arch::Memory {
                role: MemoryRole::Bias,
                count: 1,
                depth,
                width,
                storage,
                read_latency: crate::arch::read_latency(storage),
            };
            bram::map_memory(&m, family).per_instance
        }
    };
    per.map(|_, v| v * count as f64)
}

/// One memory's placement.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Placed {
    pub role: MemoryRole,
    pub count: u32,
    pub depth: u64,
    pub width: u32,
    /// Where the design point puts it.
    pub configured: Storage,
    pub chosen: Target,
    pub resources: Resources,
}

/// The result of the placement problem.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Placement {
    pub memories: Vec<Placed>,
    /// Design totals with the memories placed so.
    pub total: Resources,
    /// Totals as the design point configures them.
    pub configured_total: Resources,
    /// Summed utilization (fractions) of the optimum and of the configured placement.
    pub cost: f64,
    pub configured_cost: f64,
    pub seconds: f64,
}

fn util_cost(r: &Resources, cap: &Resources) -> f64 {
    Kind::ALL
        .iter()
        .filter(|k| cap.get(**k) > 0.0)
        .map(|k| r.get(*k) / cap.get(*k))
        .sum()
}

/// Solves the placement of `plan`'s on-chip memories on `part` within `limits`.
/// `None` when no placement fits.
pub fn place(plan: &Plan, part: &Part, limits: &Resources) -> Option<Placement> {
    let start = std::time::Instant::now();
    let est = estimate(plan, part);
    let cap = part.capacity();
    let family = part.family;
    let mem_total: Resources = crate::estimate::memory_maps(plan, family)
        .iter()
        .filter(|m| m.storage != Storage::Ddr4)
        .map(|m| m.total)
        .sum();
    let fixed = est.total.map(|k, v| v - mem_total.get(k));
    let mems: Vec<_> = plan
        .memories
        .iter()
        .filter(|m| m.storage != Storage::Ddr4)
        .collect();
    let mut targets = vec![Target::Bram36, Target::Bram18, Target::Lutram];
    if part.uram > 0 {
        targets.push(Target::Uram);
    }
    let mut vars = ProblemVariables::new();
    let mut choice: Vec<Vec<(Target, Variable, Resources)>> = Vec::new();
    for m in &mems {
        choice.push(
            targets
                .iter()
                .map(|&t| {
                    (
                        t,
                        vars.add(variable().binary()),
                        cost(t, m.count, m.depth, m.width, family),
                    )
                })
                .collect(),
        );
    }
    let mut objective = Expression::from(0.0);
    for c in &choice {
        for (_, v, r) in c {
            objective += util_cost(r, &cap) * *v;
        }
    }
    let mut model = vars.minimise(objective).using(good_lp::microlp);
    for c in &choice {
        let one: Expression = c.iter().map(|(_, v, _)| *v).sum();
        model.add_constraint(one.eq(1.0));
    }
    for k in Kind::ALL {
        let used: Expression = choice
            .iter()
            .flat_map(|c| c.iter().map(move |(_, v, r)| r.get(k) * *v))
            .sum();
        model.add_constraint(used.leq(limits.get(k) - fixed.get(k)));
    }
    let sol = model.solve().ok()?;
    let mut memories = Vec::new();
    let mut total = fixed;
    for (m, c) in mems.iter().zip(&choice) {
        let (t, _, r) = c
            .iter()
            .max_by(|a, b| sol.value(a.1).total_cmp(&sol.value(b.1)))
            .expect("every memory has options");
        total += *r;
        memories.push(Placed {
            role: m.role,
            count: m.count,
            depth: m.depth,
            width: m.width,
            configured: m.storage,
            chosen: *t,
            resources: *r,
        });
    }
    Some(Placement {
        cost: util_cost(&total, &cap),
        configured_cost: util_cost(&est.total, &cap),
        memories,
        total,
        configured_total: est.total,
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DesignPoint;

    #[test]
    fn placement_is_no_worse_than_the_configured_one_and_matches_brute_force() {
        let dp = DesignPoint::paper();
        let plan = Plan::new(&dp);
        let part = crate::device::lookup("xcvu9p").unwrap();
        let cap = part.capacity();
        let p = place(&plan, part, &cap).unwrap();
        assert!(p.cost <= p.configured_cost + 1e-9);
        // Brute force over every assignment of the 5 memories to 4 targets.
        let est = estimate(&plan, part);
        let mem_total: Resources = crate::estimate::memory_maps(&plan, part.family)
            .iter()
            .map(|m| m.total)
            .sum();
        let fixed = est.total.map(|k, v| v - mem_total.get(k));
        let targets = [Target::Bram36, Target::Bram18, Target::Lutram, Target::Uram];
        let n = plan.memories.len();
        let mut best = f64::INFINITY;
        for code in 0..4usize.pow(n as u32) {
            let mut t = fixed;
            let mut c = code;
            for m in &plan.memories {
                t += cost(targets[c % 4], m.count, m.depth, m.width, part.family);
                c /= 4;
            }
            if Kind::ALL.iter().all(|k| t.get(*k) <= cap.get(*k) + 1e-9) {
                best = best.min(util_cost(&t, &cap));
            }
        }
        assert!(
            (p.cost - best).abs() < 1e-6,
            "ilp {} vs brute force {}",
            p.cost,
            best
        );
    }

    #[test]
    fn impossible_budget_has_no_placement() {
        let plan = Plan::new(&DesignPoint::paper());
        let part = crate::device::lookup("xc7z020").unwrap();
        assert!(place(&plan, part, &part.capacity()).is_none());
    }
}
