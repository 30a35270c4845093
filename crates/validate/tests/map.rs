//! Design maps: thread-count independence, shards merged back byte for byte,
//! boundary points equal to the one-parameter events, RK45 spot check.

use ihbm::{CurveOptions, EventKind, GearParams, Parameter};
use validate::map::{boundary_csv, cells_csv, compute, merge_csv};

fn grid() -> (Vec<f64>, Vec<f64>) {
    let ps = vec![0.1, 0.2, 0.3, 0.45];
    let ws: Vec<f64> = (0..41).map(|i| 0.7 + 0.4 * i as f64 / 40.0).collect();
    (ps, ws)
}

fn run(threads: usize, shard: (usize, usize)) -> (String, String) {
    let (ps, ws) = grid();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    let rows = pool
        .install(|| compute(&GearParams::baseline(), Parameter::Mu, &ps, &ws, &CurveOptions::default(), shard))
        .unwrap();
    (cells_csv(&rows), boundary_csv(&rows))
}

#[test]
fn map_is_deterministic_across_threads_and_shards() {
    let one = run(1, (1, 1));
    let two = run(2, (1, 1));
    assert_eq!(one, two, "1 and 2 threads must give byte-identical CSV");
    let shards: Vec<(String, String)> = (1..=3).map(|k| run(2, (k, 3))).collect();
    let cells = merge_csv(&shards.iter().map(|s| s.0.clone()).collect::<Vec<_>>()).unwrap();
    let bound = merge_csv(&shards.iter().map(|s| s.1.clone()).collect::<Vec<_>>()).unwrap();
    assert_eq!(cells, one.0, "merged shards differ from the unsharded map");
    assert_eq!(bound, one.1);
    // the map is not trivial: several regimes and coexistence occur
    assert!(one.0.contains("double_sided") && one.0.contains("no_impact"));
    assert!(
        one.0.lines().skip(1).any(|l| l.split(',').nth(4) == Some("3")),
        "three coexisting stable responses somewhere"
    );
}

#[test]
fn boundary_points_are_the_one_parameter_events() {
    let (ps, ws) = grid();
    let rows = compute(&GearParams::baseline(), Parameter::Mu, &ps, &ws, &CurveOptions::default(), (1, 1)).unwrap();
    for (i, &mu) in ps.iter().enumerate() {
        let p = GearParams { mu, ..GearParams::baseline() };
        let c = ihbm::frequency_response(&p, ws[0], ws[ws.len() - 1], &CurveOptions::default()).unwrap();
        let events: Vec<f64> =
            c.events.iter().filter(|e| e.kind != EventKind::PeriodDoubling).map(|e| e.omega).collect();
        let row: Vec<f64> = rows[i].boundary.iter().map(|b| b.omega).collect();
        assert_eq!(events.len(), row.len());
        for (a, b) in events.iter().zip(&row) {
            assert!((a - b).abs() < 1e-6);
        }
    }
}

/// Spot checks: at a stable cell of each regime, RK45 from the IHBM state of
/// the worst stable response stays on the orbit and shows the same regime.
#[test]
fn rk45_spot_checks_of_cells_in_every_regime() {
    let (ps, ws) = grid();
    let rows = compute(&GearParams::baseline(), Parameter::Mu, &ps, &ws, &CurveOptions::default(), (1, 1)).unwrap();
    for regime in [ihbm::Regime::DoubleSided, ihbm::Regime::SingleSided, ihbm::Regime::NoImpact] {
        let cell = rows[1]
            .cells
            .iter()
            .find(|c| c.worst == Some(regime) && c.stable_count == 1)
            .or_else(|| rows[1].cells.iter().find(|c| c.worst == Some(regime)))
            .unwrap_or_else(|| panic!("a {regime:?} cell at mu = 0.2"));
        let p = GearParams { mu: cell.p, ..GearParams::baseline() };
        // the worst stable response at this Omega, found on the curve and re-solved there
        let c = ihbm::frequency_response(&p, ws[0], ws[ws.len() - 1], &CurveOptions::default()).unwrap();
        let seg = c
            .points
            .windows(2)
            .filter(|w| (w[0].omega - cell.omega) * (w[1].omega - cell.omega) <= 0.0 && w[0].stable && w[1].stable)
            .max_by(|a, b| a[0].x_max.total_cmp(&b[0].x_max))
            .unwrap();
        let hb = ihbm::solve_from(&p, cell.omega, Some(&seg[0].coeffs), &ihbm::SolveOptions::default()).unwrap();
        assert!(hb.floquet.stable && hb.solution.regime() == regime, "{regime:?} at Omega {}", cell.omega);
        let st = gearsim::steady_state(&p, cell.omega, hb.solution.state_at(0.0), &gearsim::SteadyOptions::default())
            .unwrap();
        assert_eq!(st.order, 1);
        assert_eq!(ihbm::Regime::classify(st.x_min, p.backlash), regime);
        // the map runs at N = 11: a double-sided orbit's truncation error is ~2e-5 there
        assert!(
            (st.x_max - hb.solution.x_max()).abs() < 1e-4 * hb.solution.x_max().abs(),
            "{regime:?}: {} vs {}",
            st.x_max,
            hb.solution.x_max()
        );
    }
}

/// The fold and grazing curves traced between the rows pass through every
/// located event of every row (including rows that did not seed a curve) to 1e-6.
#[test]
fn boundary_curves_pass_through_every_row_event() {
    let (ps, ws) = grid();
    let rows = compute(&GearParams::baseline(), Parameter::Mu, &ps, &ws, &CurveOptions::default(), (1, 1)).unwrap();
    let boundary: Vec<_> = rows.iter().flat_map(|r| r.boundary.iter().cloned()).collect();
    let curves = validate::map::boundary_curves(
        &GearParams::baseline(),
        Parameter::Mu,
        &ps,
        &ws,
        &CurveOptions::default(),
        &boundary,
    )
    .unwrap();
    assert!(curves.iter().any(|c| c.kind == "fold") && curves.iter().any(|c| c.kind == "grazing"));
    let (on, all, worst) = validate::map::curve_agreement(&curves, &boundary);
    assert!(all >= 20, "the test grid has many boundary events ({all})");
    assert_eq!(on, all, "every row event lies on a traced curve");
    assert!(worst < 1e-6, "curve vs row events: {worst:e}");
    // row 1 seeded nothing (seeds: middle, first, last), so its events test the curves between seeds
    assert!(curves.iter().all(|c| c.seed_row != 1));
    assert!(boundary.iter().any(|b| b.row == 1));
}

/// `run --shard K/3` three times and `merge_map` give the files of the unsharded run, byte for byte.
#[test]
fn merged_shards_give_the_unsharded_files() {
    let text = "[model]\nmu = 0.2\n[[study]]\nkind = \"map\"\nname = \"m\"\nparameter = \"mu\"\nfrom = 0.1\nto = 0.45\nrows = 5\nomega_from = 0.7\nomega_to = 1.1\ncolumns = 21\n";
    let v = validate::config::Config::parse(text, "inline.toml").unwrap();
    let st = &v.config.studies[0];
    let whole = validate::studies::run_study(&v, st).unwrap();
    let (mut cells, mut boundary) = (Vec::new(), Vec::new());
    for k in 1..=3 {
        let mut vk = v.clone();
        vk.shard = (k, 3);
        let out = validate::studies::run_study(&vk, st).unwrap();
        let get = |suffix: &str| {
            let f = out.files.iter().find(|f| f.0 == format!("m_{suffix}.shard{k}of3.csv")).unwrap();
            String::from_utf8(f.1.clone()).unwrap()
        };
        cells.push(get("cells"));
        boundary.push(get("boundary"));
    }
    let (_, merged) = validate::studies::merge_map(&v, st, &cells, &boundary).unwrap();
    let names: Vec<&str> = merged.iter().map(|f| f.0.as_str()).collect();
    assert_eq!(names, ["m_cells.csv", "m_boundary.csv", "m_curves.csv", "m.svg"]);
    for (name, bytes) in &merged {
        let w = whole.files.iter().find(|f| &f.0 == name).unwrap_or_else(|| panic!("{name} missing"));
        assert!(&w.1 == bytes, "{name} differs between the unsharded run and the merged shards");
    }
    // a missing shard is an error, not a smaller map
    assert!(validate::studies::merge_map(&v, st, &cells[..2], &boundary[..2]).is_err());
}
