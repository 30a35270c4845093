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

/// Spot check: at a stable cell, RK45 from the IHBM state stays on the orbit
/// and shows the same regime.
#[test]
fn rk45_spot_check_of_a_double_sided_cell() {
    let (ps, ws) = grid();
    let rows = compute(&GearParams::baseline(), Parameter::Mu, &ps, &ws, &CurveOptions::default(), (1, 1)).unwrap();
    let cell = rows[1]
        .cells
        .iter()
        .find(|c| c.worst == Some(ihbm::Regime::DoubleSided))
        .expect("a double-sided cell at mu = 0.2");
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
    assert!(hb.floquet.stable && hb.solution.regime() == ihbm::Regime::DoubleSided);
    let st =
        gearsim::steady_state(&p, cell.omega, hb.solution.state_at(0.0), &gearsim::SteadyOptions::default()).unwrap();
    assert_eq!(st.order, 1);
    assert_eq!(ihbm::Regime::classify(st.x_min, p.backlash), ihbm::Regime::DoubleSided);
    assert!(
        (st.x_max - hb.solution.x_max()).abs() < 1e-3 * hb.solution.x_max().abs(),
        "{} vs {}",
        st.x_max,
        hb.solution.x_max()
    );
}
