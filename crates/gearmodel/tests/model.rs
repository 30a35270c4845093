//! Validation names the field; parameters read back what was set; the named
//! models' mappings reproduce the physical static equilibrium.

use gearmodel::{GearParams, GearedRotor, IdlerSet, Model, ModelError, ModelParam, SteTerm};

fn idler() -> IdlerSet {
    IdlerSet {
        inertia: [2e-3, 1e-3, 4e-3],
        base_radius: [0.04, 0.03, 0.06],
        mesh_stiffness: [2e8, 1.5e8],
        stiffness_variation: [0.2 * 2e8, 0.16 * 1.5e8],
        mesh_phase: 0.7,
        mesh_damping: [800.0, 600.0],
        input_torque: 100.0,
        output_torque: None,
        backlash: [2e-5, 3e-5],
        ste: [vec![SteTerm { harmonic: 1, cos: 5e-6, sin: 0.0 }], vec![]],
    }
}

fn rotor() -> GearedRotor {
    GearedRotor {
        mass: [2.0, 5.0],
        inertia: [2e-3, 2e-2],
        base_radius: [0.04, 0.12],
        bearing_stiffness: [1e8, 1.5e8],
        bearing_damping: [300.0, 400.0],
        bearing_clearance: [1e-5, 2e-5],
        mesh_stiffness: 3e8,
        stiffness_variation: 0.2 * 3e8,
        mesh_damping: 500.0,
        backlash: 5e-5,
        torque: [100.0, 0.0],
        ste: vec![],
    }
}

#[test]
fn idler_mapping_gives_the_static_mesh_forces() {
    let s = idler();
    let (m, map) = s.to_model().unwrap();
    // statically both mesh forces are T1 / r1: A^-1 p = F, i.e. load = F / (k1 b1)
    let f = s.input_torque / s.base_radius[0];
    for i in 0..2 {
        assert!((m.load[i] - f / (s.mesh_stiffness[0] * s.backlash[0])).abs() < 1e-12 * m.load[i].abs(), "{i}");
    }
    assert_eq!(m.elements[1].stiffness_harmonics[0].phase, 0.7);
    assert!((m.elements[0].stiffness_harmonics[0].eps - 0.1).abs() < 1e-15, "eps = dk / (2 k)");
    assert!((m.elements[0].ste[0].cos - 0.25).abs() < 1e-15);
    assert!((m.elements[1].gap - 1.5).abs() < 1e-15);
    // M = A^-1 A11: M A / A11 = I
    let [i1, i2, i3] = s.inertia;
    let [r1, r2, r3] = s.base_radius;
    let a = [[r1 * r1 / i1 + r2 * r2 / i2, -r2 * r2 / i2], [-r2 * r2 / i2, r2 * r2 / i2 + r3 * r3 / i3]];
    for i in 0..2 {
        for j in 0..2 {
            let v: f64 = (0..2).map(|k| m.mass[i][k] * a[k][j] / a[0][0]).sum();
            assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12, "M A / A11 at {i},{j}: {v}");
        }
    }
    assert!(map.omega_n > 0.0 && map.lines.len() >= 4);
}

#[test]
fn geared_rotor_mapping_gives_the_torsional_load() {
    let r = rotor();
    let (m, _) = r.to_model().unwrap();
    let me = 2e-3 * 2e-2 / (2e-3 * 0.12f64.powi(2) + 2e-2 * 0.04f64.powi(2));
    // T_g = 0: F_T = m_e r_p T_p / I_p, the static mesh force T_p / r_p scaled by k_m b when I_g -> inf
    let ft = me * 0.04 * 100.0 / 2e-3;
    assert!((m.load[2] - ft / (3e8 * 5e-5)).abs() < 1e-12 * ft);
    assert_eq!(m.elements[2].direction, vec![1.0, -1.0, 1.0]);
    assert!((m.elements[0].gap - 0.2).abs() < 1e-15 && (m.mass[2][2] - 1.0).abs() < 1e-15);
}

#[test]
fn bad_models_name_the_field() {
    let base = GearParams::baseline().to_model();
    type Mutation = Box<dyn Fn(&mut Model)>;
    let cases: Vec<(Mutation, &str)> = vec![
        (
            Box::new(|m| {
                m.mass = vec![vec![1.0, 2.0], vec![0.0, 1.0]];
                m.damping.clear();
                m.stiffness.clear();
            }),
            "mass[1][0]",
        ),
        (Box::new(|m| m.mass = vec![vec![-1.0]]), "mass"),
        (Box::new(|m| m.elements[0].direction = vec![1.0, 0.0]), "element[0].direction"),
        (Box::new(|m| m.elements[0].gap = -1.0), "element[0].gap"),
        (Box::new(|m| m.elements[0].name = "a b".into()), "element[0].name"),
        (Box::new(|m| m.load = vec![f64::NAN]), "load[0]"),
        (Box::new(|m| m.elements[0].stiffness_harmonics[0].eps = 0.6), "element[0].stiffness_harmonics"),
        (Box::new(|m| m.forcing[0].omega2_cos = vec![1.0, 2.0]), "forcing[0].omega2_cos"),
        (Box::new(|m| m.elements.push(m.elements[0].clone())), "element[1].name"),
        (Box::new(|m| m.damping = vec![vec![0.0, 0.0]]), "damping[0]"),
    ];
    for (mutate, field) in cases {
        let mut m = base.clone();
        mutate(&mut m);
        match m.validated() {
            Err(ModelError::Field { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    let mut r = rotor();
    r.bearing_clearance[1] = -1.0;
    assert!(matches!(r.to_model(), Err(ModelError::Field { field, .. }) if field == "bearing_clearance[1]"));
}

#[test]
fn parameters_round_trip_by_name() {
    let (m, _) = rotor().to_model().unwrap();
    for name in [
        "omega",
        "load[2]",
        "mass[0][0]",
        "stiffness[0][2]",
        "mesh.gap",
        "mesh.k",
        "mesh.eps1",
        "mesh.phase1",
        "bearing_p.damping",
        "ste.mesh.cos1",
        "bearing_g.eps2",
    ] {
        let p = ModelParam::parse(name, &m).unwrap();
        assert_eq!(p.name(&m).replace(".stiffness", ".k"), name);
        if p != ModelParam::Omega {
            let mut m2 = m.clone();
            m2.set(p, 0.0125);
            assert_eq!(m2.get(p), 0.0125, "{name}");
        }
    }
    for bad in ["load[3]", "mass[0]", "nosuch.gap", "mesh.eps0", "mu", "forcing[0].cos[0]"] {
        assert!(ModelParam::parse(bad, &m).is_err(), "{bad}");
    }
    // the spur aliases keep C = 2 eps mu
    let mut s = GearParams::baseline().to_model();
    let eps = ModelParam::parse("eps", &s).unwrap();
    s.set(eps, 0.1);
    assert!((s.damping[0][0] - 2.0 * 0.1 * 0.2).abs() < 1e-16);
    let f2 = ModelParam::parse("f2", &s).unwrap();
    assert!((s.get(f2) - 0.02).abs() < 1e-16);
}
