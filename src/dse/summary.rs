//! What a sweep report says, as data: counts, invalid reasons, the best point per
//! objective, the front, where the paper's design stands, and what the plots need.
//! Written as `summary.json`; `plot DIR` reads it back.

use super::record::{self, Record};
use super::spec::{Metric, SweepSpec};
use super::sweep::Outcome;
use crate::arch::Plan;
use crate::config::DesignPoint;
use crate::resources::Resources;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One design point as reports show it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointSummary {
    pub index: Option<u64>,
    pub label: String,
    /// Axis values (short names), as strings.
    pub params: BTreeMap<String, String>,
    pub part: String,
    pub resources: Resources,
    pub utilization: Resources,
    pub cycles: u64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub latency_ms: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub fps: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub gops: f64,
    #[serde(deserialize_with = "crate::util::serde_f64::nullable")]
    pub dsp_efficiency: f64,
    /// BEV MaxF of the fixed-point datapath and its class agreement with the float
    /// reference (null unless the sweep validates).
    #[serde(default = "nan", deserialize_with = "crate::util::serde_f64::nullable")]
    pub max_f: f64,
    #[serde(default = "nan", deserialize_with = "crate::util::serde_f64::nullable")]
    pub agreement: f64,
    pub fits: bool,
    pub feasible: bool,
    pub violations: String,
}

impl PointSummary {
    pub fn from_record(spec: &SweepSpec, r: &Record, label: String) -> PointSummary {
        let dp = record::point_at(spec, r.index);
        let params = spec
            .axes
            .iter()
            .zip(super::space::decode(spec, r.index))
            .map(|(a, vi)| (a.param.short.to_string(), a.values[vi].to_string()))
            .collect();
        Self::build(Some(r.index), label, params, &dp, r)
    }

    fn build(
        index: Option<u64>,
        label: String,
        params: BTreeMap<String, String>,
        dp: &DesignPoint,
        r: &Record,
    ) -> PointSummary {
        let part = dp
            .target
            .part_ref()
            .map(|p| p.name.clone())
            .unwrap_or_else(|_| dp.target.part.clone());
        PointSummary {
            index,
            label,
            params,
            part,
            resources: r.resources,
            utilization: r.utilization,
            cycles: r.cycles,
            latency_ms: r.latency_ms,
            fps: r.fps,
            gops: r.gops,
            dsp_efficiency: r.dsp_efficiency,
            max_f: r.max_f,
            agreement: r.agreement,
            fits: r.fits,
            feasible: r.feasible(),
            violations: r.violation_list(),
        }
    }
}

/// A front point that dominates the paper's design, and by how much (per objective, %).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dominator {
    pub index: u64,
    /// Relative change against the paper's design for each objective metric, in % (null
    /// when the metric was not measured).
    pub change_pct: BTreeMap<String, Option<f64>>,
}

/// The paper's design against the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperStanding {
    /// What the paper reports (Table II, 16.9 ms).
    pub reported_latency_ms: f64,
    pub reported_resources: Resources,
    /// The paper's design through this tool's models, with the sweep's budgets.
    pub model: PointSummary,
    /// No feasible front point dominates it.
    pub on_front: bool,
    /// Front points that dominate it (most improved first, at most 10).
    pub dominated_by: Vec<Dominator>,
    pub dominated_count: usize,
}

/// A part's capacity and budget limits, for the plots' lines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartLimits {
    pub name: String,
    pub capacity: Resources,
    pub limits: Resources,
}

/// Cycles of one layer of a chosen point, by where they go (from the cycle simulator).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayerCycles {
    pub layer: u32,
    pub passes: u32,
    pub cycles: u64,
    /// Scan cycles that complete an output word.
    pub stream: u64,
    /// Line-buffer fill and the window's row wrap.
    pub fill: u64,
    /// Padding-RAM writes of the layer's input.
    pub load: u64,
    /// Pipeline drain and FSM turnarounds.
    pub control: u64,
    /// Stall cycles of every cause (DDR4, ports, weights).
    pub stalls: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InvalidReason {
    pub field: String,
    pub count: u64,
    pub example: String,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Best {
    pub objective: String,
    pub point: PointSummary,
}

/// Everything `summary.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub name: String,
    pub description: String,
    pub file: String,
    pub objectives: Vec<String>,
    pub objective_metrics: Vec<String>,
    pub constraints: BTreeMap<String, f64>,
    pub axes: Vec<(String, Vec<String>)>,
    pub total: u64,
    pub evaluated: u64,
    pub invalid_count: u64,
    pub feasible: u64,
    pub front_size: usize,
    /// Wall time of the evaluation (printed, never written: the report stays deterministic).
    #[serde(skip)]
    pub seconds: f64,
    pub invalid: Vec<InvalidReason>,
    pub best: Vec<Best>,
    /// The front (at most `FRONT_IN_JSON` points; pareto.csv has all).
    pub front: Vec<PointSummary>,
    pub paper: Option<PaperStanding>,
    pub parts: Vec<PartLimits>,
    /// The point whose per-layer cycles are plotted (the best of the first objective).
    pub per_layer_point: Option<u64>,
    pub per_layer: Vec<LayerCycles>,
    /// Bit-accurate validation of the best front points, when asked for.
    #[serde(default)]
    pub validation: Vec<Pick>,
    /// Every arithmetic validated (accuracy is shared by the points with that arithmetic).
    #[serde(default)]
    pub accuracy: Vec<super::accuracy::Entry>,
    /// Which scans and weights the validation used.
    #[serde(default)]
    pub accuracy_source: String,
}

/// A validated pick of the front.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pick {
    pub point: PointSummary,
    pub accuracy: super::accuracy::Accuracy,
}

/// Validates the `k` best front points (by the first objective, ties by the others).
pub fn validate_picks(
    spec: &SweepSpec,
    o: &Outcome,
    k: usize,
    cache: &mut super::accuracy::Cache,
) -> crate::error::Result<Vec<Pick>> {
    let mut front = o.front.clone();
    front.sort_by(|a, b| {
        let ka = a.key(&spec.objectives);
        let kb = b.key(&spec.objectives);
        ka.iter()
            .zip(&kb)
            .map(|(x, y)| x.total_cmp(y))
            .find(|c| c.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.index.cmp(&b.index))
    });
    front
        .iter()
        .take(k)
        .map(|r| {
            let accuracy = cache.get(&record::point_at(spec, r.index))?;
            Ok(Pick {
                point: PointSummary::from_record(spec, r, format!("pick #{}", r.index)),
                accuracy,
            })
        })
        .collect()
}

/// Front points listed in summary.json.
pub const FRONT_IN_JSON: usize = 1000;

/// The per-layer cycles of a point, from the cycle simulator's fast mode (empty when the
/// plan cannot run).
pub fn per_layer(plan: &Plan) -> Vec<LayerCycles> {
    let Ok(r) = crate::sim::simulate(plan, crate::sim::Mode::Fast, false) else {
        return Vec::new();
    };
    r.layers
        .iter()
        .map(|l| {
            let b = &l.breakdown;
            LayerCycles {
                layer: l.layer,
                passes: l.passes,
                cycles: l.end - l.start,
                stream: b.stream,
                fill: b.fill + b.edge,
                load: b.load,
                control: b.drain + b.pass_turnaround + b.layer_turnaround,
                stalls: b.stalls.total(),
            }
        })
        .collect()
}

fn nan() -> f64 {
    f64::NAN
}

fn paper_standing(
    spec: &SweepSpec,
    o: &Outcome,
    accuracy: Option<&mut super::accuracy::Cache>,
) -> crate::error::Result<PaperStanding> {
    let mut dp = DesignPoint::paper();
    dp.target.budget_pct = spec.base.target.budget_pct.clone();
    let mut r = record::evaluate_point(&dp, u64::MAX, &spec.constraints);
    if let Some(c) = accuracy {
        r.set_accuracy(&c.get(&dp)?, &spec.constraints);
    }
    let key = r.key(&spec.objectives);
    let n = spec.objectives.len();
    let mut doms: Vec<(f64, Dominator)> = o
        .front
        .iter()
        .filter(|f| super::pareto::dominates(&f.key(&spec.objectives), &key, n))
        .map(|f| {
            let change: BTreeMap<String, Option<f64>> = spec
                .objectives
                .iter()
                .map(|ob| {
                    let (a, b) = (f.metric(ob.metric), r.metric(ob.metric));
                    let pct = if b != 0.0 { (a / b - 1.0) * 100.0 } else { 0.0 };
                    (ob.metric.key().to_string(), pct.is_finite().then_some(pct))
                })
                .collect();
            // Most improved: the largest summed improvement over the objectives.
            let score: f64 = spec
                .objectives
                .iter()
                .map(|ob| {
                    let c = change[ob.metric.key()].unwrap_or(0.0);
                    if ob.maximize {
                        c
                    } else {
                        -c
                    }
                })
                .sum();
            (
                score,
                Dominator {
                    index: f.index,
                    change_pct: change,
                },
            )
        })
        .collect();
    doms.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.index.cmp(&b.1.index)));
    let paper = crate::reference::paper();
    Ok(PaperStanding {
        reported_latency_ms: paper.latency_ms,
        reported_resources: paper.resources,
        model: PointSummary::build(
            None,
            "paper design (model)".into(),
            BTreeMap::new(),
            &dp,
            &r,
        ),
        on_front: doms.is_empty(),
        dominated_count: doms.len(),
        dominated_by: doms.into_iter().take(10).map(|d| d.1).collect(),
    })
}

/// The parts the sweep touches, with capacities and the budget limits.
fn parts(spec: &SweepSpec) -> Vec<PartLimits> {
    let mut names: Vec<String> = vec![spec.base.target.part.clone()];
    if let Some(a) = spec.axes.iter().find(|a| a.param.short == "part") {
        names = a.values.iter().map(|v| v.to_string()).collect();
    }
    let budget = &spec.base.target.budget_pct;
    names
        .iter()
        .filter_map(|n| {
            let mut t = spec.base.target.clone();
            t.part = n.clone();
            t.part_ref().ok().map(|p| {
                let capacity = p.capacity();
                PartLimits {
                    name: p.name.clone(),
                    capacity,
                    limits: budget.limits(&capacity),
                }
            })
        })
        .collect()
}

/// Builds the summary of a finished sweep; with an accuracy cache it also validates the
/// `picks` best front points and the paper's design.
pub fn build(
    spec: &SweepSpec,
    o: &Outcome,
    mut accuracy: Option<&mut super::accuracy::Cache>,
    picks: usize,
) -> crate::error::Result<Summary> {
    let best: Vec<Best> = spec
        .objectives
        .iter()
        .zip(&o.best)
        .filter_map(|(ob, b)| {
            b.map(|r| Best {
                objective: ob.describe(),
                point: PointSummary::from_record(spec, &r, format!("best {}", ob.metric.key())),
            })
        })
        .collect();
    let per_layer_point = o.best.first().copied().flatten().map(|r| r.index);
    let per_layer = per_layer_point
        .map(|i| per_layer(&Plan::new(&record::point_at(spec, i))))
        .unwrap_or_default();
    let mut constraints = BTreeMap::new();
    if let Some(v) = spec.constraints.max_latency_ms {
        constraints.insert("max_latency_ms".into(), v);
    }
    if let Some(v) = spec.constraints.min_fps {
        constraints.insert("min_fps".into(), v);
    }
    if let Some(v) = spec.constraints.min_max_f {
        constraints.insert("min_max_f".into(), v);
    }
    if let Some(v) = spec.constraints.min_agreement {
        constraints.insert("min_agreement".into(), v);
    }
    Ok(Summary {
        name: spec.name.clone(),
        description: spec.description.clone(),
        file: spec.file.clone(),
        objectives: spec.objectives.iter().map(|o| o.describe()).collect(),
        objective_metrics: spec
            .objectives
            .iter()
            .map(|o| o.metric.key().to_string())
            .collect(),
        constraints,
        axes: spec
            .axes
            .iter()
            .map(|a| {
                (
                    a.param.short.to_string(),
                    a.values.iter().map(|v| v.to_string()).collect(),
                )
            })
            .collect(),
        total: o.total,
        evaluated: o.evaluated,
        invalid_count: o.invalid.values().map(|c| c.count).sum(),
        feasible: o.feasible,
        front_size: o.front.len(),
        seconds: o.seconds,
        invalid: o
            .invalid
            .iter()
            .map(|(f, c)| InvalidReason {
                field: f.clone(),
                count: c.count,
                example: c.example.clone(),
            })
            .collect(),
        best,
        front: o
            .front
            .iter()
            .take(FRONT_IN_JSON)
            .map(|r| PointSummary::from_record(spec, r, format!("front #{}", r.index)))
            .collect(),
        paper: Some(paper_standing(spec, o, accuracy.as_deref_mut())?),
        parts: parts(spec),
        per_layer_point,
        per_layer,
        validation: match accuracy.as_deref_mut() {
            Some(c) => validate_picks(spec, o, picks, c)?,
            None => Vec::new(),
        },
        accuracy: accuracy.as_ref().map(|c| c.entries()).unwrap_or_default(),
        accuracy_source: accuracy.as_ref().map(|c| c.describe()).unwrap_or_default(),
    })
}

/// The metric keys a summary's objectives use, parsed back.
pub fn objective_metrics(s: &Summary) -> Vec<Metric> {
    s.objective_metrics
        .iter()
        .filter_map(|m| Metric::parse(m))
        .collect()
}
