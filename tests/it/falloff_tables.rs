//! README.md's and docs/method.md §10's falloff tables are a fresh run of the quality
//! table (`benches/quality/table.rs`, which `cargo bench --bench quality` prints): the
//! block between `<!-- falloff-table:begin -->` and `<!-- falloff-table:end -->` of each
//! must be what that run writes. The rows of the bundled heads are checked here; the ICT
//! rows, which need the third-party head, by the `shared-assets` suite. Either keeps the
//! other's rows as the document has them.
//!
//! Rewrite the rows after an intended change with `MORPHMIX_BLESS=1 cargo test --test it
//! falloff_tables::` (with `--features shared-assets` and `MORPHMIX_SHARED_ASSETS` for
//! the ICT rows).

use std::collections::BTreeMap;
use std::path::PathBuf;

use crate::common::assets;

#[path = "../../benches/quality/table.rs"]
mod table;

use table::Row;

const BEGIN: &str = "<!-- falloff-table:begin -->\n";
const END: &str = "<!-- falloff-table:end -->\n";

/// A document's copy of the table: where, how its header and rows are written, which
/// cells hold paper + Hausdorff's and `smooth`'s seam / E_T, and the sentence after the
/// table that counts where `smooth` is lower.
struct Copy {
    file: &'static str,
    header: fn() -> String,
    row: fn(&Row) -> String,
    cells: (usize, usize),
    claim: fn(&Summary) -> String,
}

const COPIES: [Copy; 2] = [
    Copy {
        file: "README.md",
        header: table::readme_header,
        row: table::readme_row,
        cells: (1, 2),
        claim: |s| {
            format!(
                "`smooth` has the lower seam in {} of these {} cases and the lower E_T in {},",
                s.seam.len(),
                s.rows,
                s.energy.len()
            )
        },
    },
    Copy {
        file: "docs/method.md",
        header: table::full_header,
        row: table::full_row,
        cells: (table::BASELINE + 1, table::SMOOTH + 1),
        claim: |s| {
            let range = |ratios: &[f64]| {
                let lo = ratios.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = ratios.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                format!("{lo:.2}–{hi:.2}")
            };
            format!(
                "`smooth` lowers the seam in {} rows (to {} of paper + Hausdorff) and E_T in {} (to {}), and both in {}.",
                s.seam.len(),
                range(&s.seam),
                s.energy.len(),
                range(&s.energy),
                s.both
            )
        },
    },
];

/// Where `smooth` is lower than paper + Hausdorff, as a table shows it.
struct Summary {
    rows: usize,
    /// smooth ÷ paper + Hausdorff of the seam, in the rows where it is lower.
    seam: Vec<f64>,
    /// The same of E_T.
    energy: Vec<f64>,
    /// Rows where both are lower.
    both: usize,
}

fn summary(rows: &[&str], cells: (usize, usize)) -> Summary {
    let mut s = Summary { rows: rows.len(), seam: Vec::new(), energy: Vec::new(), both: 0 };
    for row in rows {
        let cell: Vec<&str> = row.trim().trim_matches('|').split(" | ").collect();
        let numbers = |i: usize| -> Vec<f64> {
            cell[i].split(" / ").map(|x| x.trim().parse().unwrap_or_else(|e| panic!("{row}: {e}"))).collect()
        };
        let (paper, smooth) = (numbers(cells.0), numbers(cells.1));
        if smooth[0] < paper[0] {
            s.seam.push(smooth[0] / paper[0]);
        }
        if smooth[1] < paper[1] {
            s.energy.push(smooth[1] / paper[1]);
        }
        s.both += usize::from(smooth[0] < paper[0] && smooth[1] < paper[1]);
    }
    s
}

/// Every row label, in table order: ICT first, then the bundled heads.
fn order() -> Vec<String> {
    let mut labels = table::ict(PathBuf::new()).labels();
    labels.extend(table::samples(&assets::root()).iter().flat_map(table::Cases::labels));
    labels
}

/// Where the table's body (between the markers) starts and ends in `text`.
fn split(file: &str, text: &str) -> (usize, usize) {
    let count = |marker: &str| text.matches(marker).count();
    assert_eq!((count(BEGIN), count(END)), (1, 1), "{file} must have one `{}` and one `{}`", BEGIN.trim(), END.trim());
    let start = text.find(BEGIN).unwrap() + BEGIN.len();
    let end = text.find(END).unwrap();
    assert!(start <= end, "{file}: the end marker comes before the begin marker");
    (start, end)
}

/// The rows of a table body, by label (the first cell).
fn rows_by_label(body: &str) -> BTreeMap<String, String> {
    body.lines()
        .skip(2)
        .map(|line| {
            let label = line.strip_prefix("| ").and_then(|l| l.split(" | ").next()).unwrap_or(line);
            (label.to_owned(), format!("{line}\n"))
        })
        .collect()
}

/// Measures `cases` and holds (or with MORPHMIX_BLESS=1 rewrites) their rows in every
/// copy of the table.
fn check(cases: &[table::Cases]) {
    let fresh: Vec<Row> = cases.iter().flat_map(table::rows).collect();
    let bless = std::env::var_os("MORPHMIX_BLESS").is_some_and(|v| v == "1");
    let mut problems = Vec::new();
    // Other tests rewrite README.md too.
    let _lock = assets::DOCS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    for copy in &COPIES {
        let path = assets::root().join(copy.file);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let (start, end) = split(copy.file, &text);
        let kept = rows_by_label(&text[start..end]);
        let written: BTreeMap<String, String> = fresh.iter().map(|r| (r.label.clone(), (copy.row)(r))).collect();
        let mut body = (copy.header)();
        for label in order() {
            if let Some(row) = written.get(&label).or(kept.get(&label)) {
                body.push_str(row);
            }
        }
        // The counts after the table follow from its rows; a run that changes them changes
        // what the prose around them says, which a person rewrites.
        let all_rows: Vec<&str> = body.lines().skip(2).collect();
        let claim = (copy.claim)(&summary(&all_rows, copy.cells));
        let prose: String = text[end..].split_whitespace().collect::<Vec<_>>().join(" ");
        if all_rows.len() == order().len() && !prose.contains(&claim) {
            problems.push(format!("{}: the text after the table must say, as its rows give:\n  {claim}", copy.file));
        }
        if bless {
            std::fs::write(&path, format!("{}{body}{}", &text[..start], &text[end..]))
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        } else if body != text[start..end] {
            let header = (copy.header)();
            if !text[start..end].starts_with(&header) {
                problems.push(format!("{}: the table's header is not\n{header}", copy.file));
            }
            let stale: Vec<String> = written
                .iter()
                .filter(|(label, row)| kept.get(*label) != Some(row))
                .map(|(label, row)| format!("  has:   {}  fresh: {row}", kept.get(label).map_or("(no row)\n", |r| r)))
                .collect();
            problems.push(format!("{}:\n{}", copy.file, stale.join("")));
        }
    }
    assert!(
        problems.is_empty(),
        "the falloff tables differ from a fresh run (if the change is intended, rerun with MORPHMIX_BLESS=1):\n{}",
        problems.join("\n")
    );
}

#[test]
fn the_sample_rows_of_the_falloff_tables_are_a_fresh_run() {
    check(&table::samples(&assets::root()));
}

#[cfg(feature = "shared-assets")]
#[test]
fn the_ict_rows_of_the_falloff_tables_are_a_fresh_run() {
    check(&[table::ict(assets::shared("ict-facekit/ict_facekit.glb"))]);
}
