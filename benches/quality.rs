//! The falloff quality table (`cargo bench --bench quality`): seam, E_T and nodes touched
//! (docs/method.md §10) of five falloffs — a hard mask, the paper without and with its
//! Hausdorff refinement, `smooth`, and `geodesic` + `smooth` — on fixed cases: four on
//! the ICT-FaceKit head when `MORPHMIX_SHARED_ASSETS` names the shared assets folder, and
//! four plus a left-only split on each bundled procedural head; then README.md's shorter
//! copy; then, for each preset, whether it beats paper + Hausdorff on both numbers in
//! every row, and by how much.
//!
//! The cases, the measuring and the rows are `quality/table.rs`, which
//! tests/it/falloff_tables.rs also runs to hold README.md's and docs/method.md §10's
//! copies of the table. Not timed: a table, not a benchmark.

use std::path::Path;

#[path = "quality/table.rs"]
mod table;

use table::{Row, BASELINE, METHODS};

/// The presets held against the baseline (indices into METHODS).
const PRESETS: [usize; 2] = [table::SMOOTH, 4];

fn main() {
    // `cargo bench` passes `--bench`; nothing else is read.
    let mut all = Vec::new();
    if let Some(shared) = std::env::var_os("MORPHMIX_SHARED_ASSETS") {
        all.push(table::ict(Path::new(&shared).join("ict-facekit/ict_facekit.glb")));
    }
    all.extend(table::samples(Path::new(env!("CARGO_MANIFEST_DIR"))));
    let rows: Vec<Row> = all.iter().flat_map(table::rows).collect();

    println!("seam / E_T (model units) / nodes touched outside S\n");
    print!("{}", table::full_header());
    for row in &rows {
        print!("{}", table::full_row(row));
    }
    println!("\nREADME.md's copy: seam / E_T\n");
    print!("{}", table::readme_header());
    for row in &rows {
        print!("{}", table::readme_row(row));
    }

    for preset in PRESETS {
        println!(
            "\n{} against {} (ratio = preset ÷ baseline; below 1 is better):\n",
            METHODS[preset].0, METHODS[BASELINE].0
        );
        println!("| case | seam ratio | E_T ratio | both lower |");
        println!("|---|---|---|---|");
        let mut failures = Vec::new();
        for Row { label, reports } in &rows {
            let (p, b) = (&reports[preset], &reports[BASELINE]);
            let both = p.seam < b.seam && p.energy < b.energy;
            if !both {
                failures.push(label.as_str());
            }
            let ratio = |x: f32, y: f32| if y > 0.0 { format!("{:.2}", x / y) } else { "–".to_owned() };
            println!(
                "| {label} | {} | {} | {} |",
                ratio(p.seam, b.seam),
                ratio(p.energy, b.energy),
                if both { "yes" } else { "no" }
            );
        }
        if failures.is_empty() {
            println!("\n{} beats {} on both numbers in every row.", METHODS[preset].0, METHODS[BASELINE].0);
        } else {
            println!(
                "\n{} does not beat {} on both numbers in: {}.",
                METHODS[preset].0,
                METHODS[BASELINE].0,
                failures.join("; ")
            );
        }
    }
}
