//! What `check` and `build --json` report: per planned target and region, the numbers of
//! the falloff (|S|, |B|, Nr, affected nodes, E_T), its quality (seam, reach; see
//! docs/method.md §10) and the warnings, as data and as the text `check` prints.
//!
//! The text form is rendered here, beside the data, the way [`crate::inspect`] renders
//! its own; the command line only prints it.

use serde::Serialize;

use crate::error::Warning;

/// One region's numbers, as `check` prints them.
#[derive(Debug, Clone, Serialize)]
pub struct RegionReport {
    /// The region's label (its name, or `region<i>` for inline selectors).
    pub region: String,
    /// The expression it morphs toward.
    pub target: String,
    /// Selected nodes (|S|).
    pub selected: usize,
    /// The selected nodes per material of the primitive their first vertex is in, most
    /// first (ties by material index; no material last).
    pub selected_by_material: Vec<MaterialCount>,
    /// Border nodes (|B|).
    pub border: usize,
    /// Smallest Nr over the border.
    pub rings_min: u32,
    /// Median Nr.
    pub rings_median: u32,
    /// Largest Nr.
    pub rings_max: u32,
    /// Nodes outside S with a weight above 0.
    pub affected: usize,
    /// Nodes whose weight the refinement lowered.
    pub lowered: usize,
    /// E_T (eq. 2) after refinement.
    pub energy: f32,
    /// E_T before refinement.
    pub energy_unrefined: f32,
    /// The seam measure (docs/method.md §10): 99th percentile of the curvature the
    /// weights add to the displacement, relative to the largest displacement; unitless.
    pub seam: f32,
    /// Surface distance from the selection to the farthest node with weight ≥ 0.5, in
    /// model units.
    pub reach_half: f32,
    /// Surface distance from the selection to the farthest node with weight > 0, in
    /// model units.
    pub reach_any: f32,
    /// Warnings for this region.
    pub warnings: Vec<Warning>,
}

/// Selected nodes of one material.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MaterialCount {
    /// The material index (`None`: primitives without a material).
    pub material: Option<usize>,
    /// The material's name, if it has one.
    pub name: Option<String>,
    /// Selected nodes.
    pub nodes: usize,
}

impl MaterialCount {
    fn label(&self) -> String {
        match (self.material, &self.name) {
            (Some(m), Some(n)) => format!("{n:?} (material {m})"),
            (Some(m), None) => format!("material {m}"),
            (None, _) => "no material".to_owned(),
        }
    }
}

/// One planned target on one mesh.
#[derive(Debug, Clone, Serialize)]
pub struct TargetReport {
    /// The recipe entry it was planned from.
    #[serde(skip)]
    pub entry: usize,
    /// The new target's name.
    pub name: String,
    /// The mesh index.
    pub mesh: usize,
    /// The mesh name.
    pub mesh_name: Option<String>,
    /// The base expression.
    pub base: String,
    /// D of the base expression.
    pub diameter: f32,
    /// σ(τ).
    pub sigma: u32,
    /// Target names the recipe wrote that matched an asset target spelt differently.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub renamed: Vec<Renamed>,
    /// Per region.
    pub regions: Vec<RegionReport>,
    /// Warnings about the target as a whole (one that moves no vertex).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<Warning>,
}

impl TargetReport {
    /// The mesh as messages name it: `2 ("Teeth")`, or `2` when unnamed.
    pub fn mesh_label(&self) -> String {
        match &self.mesh_name {
            Some(n) => format!("{} ({n:?})", self.mesh),
            None => self.mesh.to_string(),
        }
    }
}

/// A target name as the recipe wrote it and the asset target it matched once normalised.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Renamed {
    /// As the recipe wrote it.
    pub written: String,
    /// As the asset spells it.
    pub asset: String,
}

/// Everything `check` reports.
#[derive(Debug, Clone, Serialize)]
pub struct BuildReport {
    /// Planned targets.
    pub targets: Vec<TargetReport>,
    /// Split targets, planned and skipped.
    pub splits: Vec<super::SplitReport>,
    /// Warnings not tied to one region.
    pub warnings: Vec<Warning>,
    /// The VRM expressions a build registered (none for `check`, or for an asset that
    /// is not a VRM; then the field is left out of the JSON).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub vrm: Vec<crate::vrm::RegisteredExpression>,
}

impl BuildReport {
    /// Every warning: the report's own, then each region's, in plan order.
    pub fn all_warnings(&self) -> impl Iterator<Item = &Warning> {
        self.warnings.iter().chain(
            self.targets.iter().flat_map(|t| t.warnings.iter().chain(t.regions.iter().flat_map(|r| &r.warnings))),
        )
    }
}

/// What the columns of [`render_text`] mean: its last line (after `legend: `) and
/// part of `morphmix check --help`.
pub const LEGEND: &str = "selected = nodes in the region (|S|; by material when it spans several), border = \
selected nodes with an unselected neighbour (|B|), Nr = rings grown from the border (min/median/max), \
affected = nodes outside the region with a weight above 0, lowered = nodes whose weight the refinement \
lowered, E_T = the transition energy (eq. 2) after refinement (unrefined: before), seam = how much \
curvature the weights add (99th percentile, relative), reach = surface distance from the region to the \
farthest node with weight ≥ 0.5 and > 0";

/// The report as `morphmix check` prints it: a line per target (and the names that
/// matched once normalised), two per region (and its count by material), the region's
/// warnings under it, the target's, the report's own warnings, then the [`LEGEND`].
pub fn render_text(report: &BuildReport) -> String {
    let mut s = String::new();
    for t in &report.targets {
        s.push_str(&format!(
            "target {:?} on mesh {}{} (base {}, D = {}, σ = {})\n",
            t.name,
            t.mesh,
            t.mesh_name.as_ref().map(|n| format!(" {n:?}")).unwrap_or_default(),
            t.base,
            t.diameter,
            t.sigma
        ));
        if !t.renamed.is_empty() {
            let pairs: Vec<String> = t.renamed.iter().map(|r| format!("{} → {}", r.written, r.asset)).collect();
            s.push_str(&format!("  names matched: {}\n", pairs.join(", ")));
        }
        for r in &t.regions {
            s.push_str(&format!(
                "  region {:<14} → {:<16} selected {:>6}  border {:>5}  Nr {}/{}/{}  affected {:>6}  lowered {:>5}  E_T {:.6} (unrefined {:.6})\n",
                r.region, r.target, r.selected, r.border, r.rings_min, r.rings_median, r.rings_max, r.affected, r.lowered, r.energy, r.energy_unrefined
            ));
            s.push_str(&format!(
                "    seam {:.4}  E_T {:.6}  reach {:.4} at w ≥ 0.5, {:.4} at w > 0 (model units; {:.0} % and {:.0} % of D)\n",
                r.seam,
                r.energy,
                r.reach_half,
                r.reach_any,
                percent_of(r.reach_half, t.diameter),
                percent_of(r.reach_any, t.diameter),
            ));
            if r.selected_by_material.len() > 1 {
                let parts: Vec<String> =
                    r.selected_by_material.iter().map(|m| format!("{} {}", m.nodes, m.label())).collect();
                s.push_str(&format!("    selected by material: {}\n", parts.join(", ")));
            }
            for w in &r.warnings {
                s.push_str(&format!("    {}: {w}\n", w.label()));
            }
        }
        for w in &t.warnings {
            s.push_str(&format!("  {}: {w}\n", w.label()));
        }
    }
    for sp in &report.splits {
        match &sp.skipped {
            None => s.push_str(&format!(
                "split {:?} on mesh {} → {} + {} (smaller side {:.0} % of its movement)\n",
                sp.target,
                sp.mesh,
                sp.halves.first().map_or("", String::as_str),
                sp.halves.get(1).map_or("", String::as_str),
                100.0 * sp.smaller_share
            )),
            Some(why) => s.push_str(&format!("split {:?} on mesh {} skipped: {why}\n", sp.target, sp.mesh)),
        }
    }
    for w in &report.warnings {
        s.push_str(&format!("{}: {w}\n", w.label()));
    }
    if !report.targets.is_empty() {
        s.push_str(&format!("legend: {LEGEND}\n"));
    }
    s
}

/// `x` as a percentage of the diameter; 0 when D is 0 or not finite.
fn percent_of(x: f32, diameter: f32) -> f32 {
    if diameter > 0.0 && diameter.is_finite() {
        100.0 * x / diameter
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_region_gets_a_quality_line() {
        let region = RegionReport {
            region: "mouth".into(),
            target: "jawOpen".into(),
            selected: 10,
            selected_by_material: vec![],
            border: 4,
            rings_min: 2,
            rings_median: 2,
            rings_max: 3,
            affected: 7,
            lowered: 1,
            energy: 0.25,
            energy_unrefined: 0.5,
            seam: 0.01234,
            reach_half: 0.02,
            reach_any: 0.05,
            warnings: vec![],
        };
        let target = TargetReport {
            entry: 0,
            name: "t".into(),
            mesh: 0,
            mesh_name: None,
            base: "neutral".into(),
            diameter: 0.2,
            sigma: 1,
            renamed: vec![],
            regions: vec![region],
            warnings: vec![],
        };
        let text = render_text(&BuildReport { targets: vec![target], splits: vec![], warnings: vec![], vrm: vec![] });
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 4, "{text}");
        assert_eq!(lines[3], format!("legend: {LEGEND}"));
        assert_eq!(
            lines[2],
            "    seam 0.0123  E_T 0.250000  reach 0.0200 at w ≥ 0.5, 0.0500 at w > 0 (model units; 10 % and 25 % of D)"
        );
        assert_eq!(percent_of(1.0, 0.0), 0.0);
        assert_eq!(percent_of(1.0, f32::NAN), 0.0);
    }
}
