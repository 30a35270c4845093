//! Design maps of a generic model: shards merged back byte for byte, boundary
//! points equal to the one-parameter curves' events, the report's count of
//! points on the traced curves recomputed from the CSVs, bad shard and merge
//! inputs refused with exit 2.

use gearmodel::ModelParam;
use ihbm::frc::CurveOptions;
use ihbm::mdof_frc::{trace_model, ModelEventKind};
use std::process::Command;

/// Two meshes on an idler-type pair; a map over the first mesh's gap.
const CONFIG: &str = r#"
[model.general]
mass = [[0.6666666666666666, 0.3333333333333333], [0.3333333333333333, 0.6666666666666666]]
load = [0.5, 0.4]

[[model.general.element]]
name = "mesh1"
direction = [1.0, 0.0]
stiffness = 1.0
gap = 1.0
damping = 0.04
stiffness_harmonics = [{ harmonic = 1, eps = 0.1, phase = 0.0 }]

[[model.general.element]]
name = "mesh2"
direction = [0.0, 1.0]
stiffness = 1.0
gap = 1.0
damping = 0.04
stiffness_harmonics = [{ harmonic = 1, eps = 0.1, phase = 1.0 }]

[solver]
harmonics = 9

[[study]]
kind = "map"
name = "m"
parameter = "mesh1.gap"
from = 0.9
to = 1.1
rows = 4
omega_from = 0.5
omega_to = 1.4
columns = 31
"#;

fn file<'a>(out: &'a validate::studies::StudyOutput, name: &str) -> &'a str {
    let f = out.files.iter().find(|f| f.0 == name).unwrap_or_else(|| panic!("{name} missing"));
    std::str::from_utf8(&f.1).unwrap()
}

fn whole() -> (validate::config::Validated, validate::studies::StudyOutput) {
    let v = validate::config::Config::parse(CONFIG, "inline.toml").unwrap();
    let out = validate::studies::run_study(&v, &v.config.studies[0]).unwrap();
    (v, out)
}

#[test]
fn sharded_generic_map_merges_to_the_unsharded_files() {
    let (v, whole) = whole();
    let st = &v.config.studies[0];
    let (mut cells, mut boundary) = (Vec::new(), Vec::new());
    for k in 1..=2 {
        let mut vk = v.clone();
        vk.shard = (k, 2);
        let out = validate::studies::run_study(&vk, st).unwrap();
        cells.push(file(&out, &format!("m_cells.shard{k}of2.csv")).to_string());
        boundary.push(file(&out, &format!("m_boundary.shard{k}of2.csv")).to_string());
    }
    let (_, merged) = validate::studies::merge_map(&v, st, &cells, &boundary).unwrap();
    let names: Vec<&str> = merged.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(names, ["m_cells.csv", "m_boundary.csv", "m_curves.csv", "m.svg"]);
    for (name, bytes) in &merged {
        assert!(file(&whole, name).as_bytes() == bytes.as_slice(), "{name} differs between the run and the merge");
    }
    assert!(validate::studies::merge_map(&v, st, &cells[..1], &boundary[..1]).is_err(), "a missing shard");
    let mut damaged = cells.clone();
    damaged[1] = damaged[1].replace("single_sided", "sideways");
    assert!(validate::studies::merge_map(&v, st, &damaged, &boundary).is_err(), "a damaged shard");
}

/// Per row: the boundary points are the fold and grazing events of an
/// independent one-parameter trace at that row; the report's count of points
/// on the curves is the count recomputed from the two CSVs.
#[test]
fn boundary_points_are_the_rows_events_and_lie_on_the_curves() {
    let (v, whole) = whole();
    let g = v.generic.as_ref().unwrap();
    let par = ModelParam::parse("mesh1.gap", &g.model).unwrap();
    let points: Vec<Vec<String>> =
        file(&whole, "m_boundary.csv").lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect();
    let opts = CurveOptions { harmonics: 9, ..Default::default() };
    let mut grazing_elements = std::collections::BTreeSet::new();
    // the rows' parameter values as the cells CSV gives them
    let mut ps: Vec<f64> = Vec::new();
    for l in file(&whole, "m_cells.csv").lines().skip(1) {
        let v: Vec<&str> = l.split(',').collect();
        if v[0] == ps.len().to_string() {
            ps.push(v[1].parse().unwrap());
        }
    }
    assert_eq!(ps.len(), 4);
    for (i, p) in ps.iter().enumerate() {
        let mut m = g.model.clone();
        m.set(par, *p);
        let c = trace_model(&m, ModelParam::Omega, f64::NAN, 0.5, 1.4, None, &opts).unwrap();
        assert!(c.points.last().unwrap().omega > 1.4 - 1e-9, "row {i} traced to the end");
        let events: Vec<_> =
            c.events.iter().filter(|e| matches!(e.kind, ModelEventKind::Fold | ModelEventKind::Grazing)).collect();
        let row: Vec<&Vec<String>> = points.iter().filter(|b| b[0] == i.to_string()).collect();
        assert_eq!(events.len(), row.len(), "row {i}");
        for (e, b) in events.iter().zip(&row) {
            assert_eq!(b[2], e.kind.as_str());
            assert_eq!(b[3], e.element.clone().unwrap_or_default());
            assert_eq!(b[4], e.detail);
            let omega: f64 = b[5].parse().unwrap();
            assert!((omega - e.point.omega).abs() < 1e-9, "row {i}: {omega} vs {}", e.point.omega);
            if e.kind == ModelEventKind::Grazing {
                grazing_elements.insert(b[3].clone());
            }
        }
    }
    assert!(grazing_elements.len() == 2, "both elements graze somewhere: {grazing_elements:?}");
    // curve points exactly on a row, by (kind, element, detail); folds match folds
    let curves: Vec<Vec<String>> =
        file(&whole, "m_curves.csv").lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect();
    let on = points
        .iter()
        .filter(|b| {
            curves.iter().any(|c| {
                c[1] == b[2]
                    && (b[2] == "fold" || (c[2] == b[3] && c[3] == b[4]))
                    && c[7] == b[0]
                    && (c[9].parse::<f64>().unwrap() - b[5].parse::<f64>().unwrap()).abs() < 1e-3
            })
        })
        .count();
    assert!(on * 10 >= points.len() * 8, "{on} of {} boundary points on a curve", points.len());
    let exact = points
        .iter()
        .filter(|b| {
            curves.iter().any(|c| {
                c[1] == b[2]
                    && (b[2] == "fold" || (c[2] == b[3] && c[3] == b[4]))
                    && c[7] == b[0]
                    && (c[9].parse::<f64>().unwrap() - b[5].parse::<f64>().unwrap()).abs() < 1e-8
            })
        })
        .count();
    assert!(exact * 10 >= points.len() * 8, "{exact} of {} boundary points within 1e-8 of a curve", points.len());
    let sentence = format!("{on} of the {} boundary points located on the rows", points.len());
    assert!(whole.markdown.contains(&format!("{exact} of them within 1e-8")), "report: {}", whole.markdown);
    assert!(whole.markdown.contains(&sentence), "report: {}", whole.markdown);
}

fn spurgear(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_spurgear")).args(args).output().unwrap();
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_shard_and_merge_inputs_exit_2() {
    let dir = std::env::temp_dir().join(format!("generic_map_cli_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("map.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let (cfg_s, dir_s) = (cfg.to_str().unwrap(), dir.to_str().unwrap());
    let (code, err) = spurgear(&["run", cfg_s, "--out", dir_s, "--shard", "3/2", "--quiet"]);
    assert_eq!(code, 2, "{err}");
    let (code, err) = spurgear(&["run", cfg_s, "--out", dir_s, "--shard", "1/2", "--quiet"]);
    assert_eq!(code, 0, "{err}");
    // shard 2 of 2 missing
    let (code, err) = spurgear(&["merge", cfg_s, "--out", dir_s, "--shards", "2"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("shard 2"), "{err}");
    // shards of another split: 1 of 2 offered as the only shard
    std::fs::copy(dir.join("m_cells.shard1of2.csv"), dir.join("m_cells.shard1of1.csv")).unwrap();
    std::fs::copy(dir.join("m_boundary.shard1of2.csv"), dir.join("m_boundary.shard1of1.csv")).unwrap();
    let (code, err) = spurgear(&["merge", cfg_s, "--out", dir_s, "--shards", "1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("rows"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// An interrupted run resumed with `--resume`: rows found in the checkpoint are
/// loaded (a row altered there shows up in the output), the missing ones are
/// computed, and an unaltered partial checkpoint gives the uninterrupted files.
#[test]
fn resumed_generic_map_loads_the_checkpointed_rows() {
    let (v, whole) = whole();
    let st = &v.config.studies[0];
    let dir = std::env::temp_dir().join(format!("generic_map_resume_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ctx = |resume| validate::studies::RunContext { out: Some(dir.clone()), resume, ..Default::default() };
    // a first run leaves its rows in the checkpoint (it is removed only after writing files)
    let first = validate::studies::run_study_in(&v, st, &ctx(false)).unwrap();
    assert!(first.checkpoint.is_some());
    let ckdir = dir.join(".checkpoint").join("m");
    std::fs::remove_file(ckdir.join("row2.json")).unwrap();
    let resumed = validate::studies::run_study_in(&v, st, &ctx(true)).unwrap();
    assert!(resumed.markdown.contains("_Resumed: 3 finished rows"), "{}", resumed.markdown);
    for (name, bytes) in &whole.files {
        assert!(file(&resumed, name).as_bytes() == bytes.as_slice(), "{name} differs after resuming");
    }
    // a stored row is used as stored
    let row1 = ckdir.join("row1.json");
    let text = std::fs::read_to_string(&row1).unwrap();
    assert!(text.contains("\"single_sided\""), "{text}");
    std::fs::write(&row1, text.replace("\"single_sided\"", "\"no_contact\"")).unwrap();
    let altered = validate::studies::run_study_in(&v, st, &ctx(true)).unwrap();
    assert_ne!(file(&altered, "m_cells.csv"), file(&whole, "m_cells.csv"));
    std::fs::remove_dir_all(&dir).ok();
}

/// Every boundary curve of the shipped geared rotor's clearance map has a
/// point exactly on every row it crosses: between two of the curve's own
/// points on either side of a row's `p` lies a station point at that `p`.
/// (From the chord of the two points alone, Newton at the row's `p` failed
/// on two fold curves once the steps grew longer, and on one before.)
#[test]
fn rotor_boundary_curves_have_a_point_on_every_row_they_cross() {
    let cfg = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/geared_rotor.toml");
    let v = validate::config::Config::load(&cfg).unwrap();
    let map = v.config.studies.iter().find(|s| matches!(s, validate::config::Study::Map { .. })).unwrap();
    let out = validate::studies::run_study(&v, map).unwrap();
    let rows: Vec<Vec<String>> = file(&out, "rotor_clearance_map_curves.csv")
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    // columns: curve, kind, element, detail, seed_row, start_stop, end_stop, row, p, omega
    let p = |r: &Vec<String>| r[8].parse::<f64>().unwrap();
    let mut row_p: Vec<f64> = rows.iter().filter(|r| !r[7].is_empty()).map(p).collect();
    row_p.sort_by(f64::total_cmp);
    row_p.dedup();
    assert_eq!(row_p.len(), 8, "rows met by the curves: {row_p:?}");
    let (mut crossings, mut curves) = (0, 0);
    for curve in rows.chunk_by(|a, b| a[0] == b[0]) {
        curves += 1;
        let own: Vec<usize> = (0..curve.len()).filter(|&i| curve[i][7].is_empty()).collect();
        for w in own.windows(2) {
            let (pa, pb) = (p(&curve[w[0]]), p(&curve[w[1]]));
            for &s in row_p.iter().filter(|&&s| (pa - s) * (pb - s) < 0.0) {
                crossings += 1;
                let station = curve[w[0] + 1..w[1]].iter().any(|r| !r[7].is_empty() && p(r) == s);
                assert!(station, "curve {} crosses p = {s} between {pa} and {pb} without a point on it", curve[0][0]);
            }
        }
    }
    // measured: 44 curves, 234 crossings
    assert!(curves >= 40 && crossings >= 200, "{curves} curves, {crossings} row crossings");
}
