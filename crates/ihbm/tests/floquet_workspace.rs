//! The Floquet workspace a branch monitor keeps between points gives the
//! multipliers of `floquet_multipliers` bit for bit, over frequencies and
//! contact sets of every kind, and rebuilds the model's parts exactly when
//! the model's version says its matrices changed.

use backlash::{ContactInterval, ContactState};
use gearmodel::{reference, Model, ModelParam};
use ihbm::mdof_floquet::{floquet_multipliers, FloquetWorkspace, ModelFloquet};
use ihbm::{ModelHb, MonodromyOptions};

/// Contact intervals of every element for case `k`: full contact, none, one
/// drive interval, or drive and back contact with a gap between.
fn intervals(model: &Model, k: usize) -> Vec<Vec<ContactInterval>> {
    let iv = |start: f64, end: f64, state| ContactInterval { start, end, state };
    let two_pi = std::f64::consts::TAU;
    (0..model.elements.len())
        .map(|e| match (k + e) % 4 {
            0 => vec![iv(0.0, two_pi, ContactState::Drive)],
            1 => vec![iv(0.0, two_pi, ContactState::Separated)],
            2 => vec![
                iv(0.0, 0.7 + 0.1 * e as f64, ContactState::Drive),
                iv(0.7 + 0.1 * e as f64, two_pi, ContactState::Separated),
            ],
            _ => vec![
                iv(0.0, 1.1, ContactState::Drive),
                iv(1.1, 2.9, ContactState::Separated),
                iv(2.9, 4.0 + 0.2 * e as f64, ContactState::Back),
                iv(4.0 + 0.2 * e as f64, two_pi, ContactState::Separated),
            ],
        })
        .collect()
}

fn bits(f: &ModelFloquet) -> (Vec<u64>, Vec<(u64, u64)>, u64, u64) {
    (
        f.monodromy.iter().map(|v| v.to_bits()).collect(),
        f.multipliers.iter().map(|m| (m.0.to_bits(), m.1.to_bits())).collect(),
        f.spectral_radius.to_bits(),
        f.liouville_error.to_bits(),
    )
}

fn fresh(model: &Model, omega: f64, ivs: &[Vec<ContactInterval>]) -> ModelFloquet {
    let refs: Vec<&[ContactInterval]> = ivs.iter().map(|v| v.as_slice()).collect();
    floquet_multipliers(model, omega, 1, &refs, MonodromyOptions::default()).expect("multipliers")
}

fn kept(
    ws: &mut FloquetWorkspace,
    model: &Model,
    version: u64,
    omega: f64,
    ivs: &[Vec<ContactInterval>],
) -> ModelFloquet {
    let refs: Vec<&[ContactInterval]> = ivs.iter().map(|v| v.as_slice()).collect();
    ws.floquet_multipliers(model, version, omega, 1, &refs, MonodromyOptions::default()).expect("multipliers")
}

#[test]
fn kept_parts_give_the_multipliers_bit_for_bit() {
    for model in [reference::rotor_3dof(), reference::idler_2dof()].map(|m| m.validated().expect("model")) {
        let mut ws = FloquetWorkspace::default();
        for (k, omega) in [0.55, 1.3, 0.8, 2.1, 0.61, 1.7].into_iter().enumerate() {
            let ivs = intervals(&model, k);
            assert_eq!(
                bits(&kept(&mut ws, &model, 0, omega, &ivs)),
                bits(&fresh(&model, omega, &ivs)),
                "omega {omega}"
            );
        }
    }
}

#[test]
fn a_new_model_version_rebuilds_the_parts() {
    let mut model = reference::rotor_3dof().validated().expect("model");
    let mut ws = FloquetWorkspace::default();
    let ivs = intervals(&model, 3);
    kept(&mut ws, &model, 0, 1.1, &ivs);
    let c = model.get(ModelParam::Damping(0, 0));
    model.set(ModelParam::Damping(0, 0), 3.0 * c + 0.05);
    let changed = fresh(&model, 1.1, &ivs);
    // the same version: the parts of the old matrices stay (what the version is for)
    assert_ne!(bits(&kept(&mut ws, &model, 0, 1.1, &ivs)), bits(&changed));
    assert_eq!(bits(&kept(&mut ws, &model, 1, 1.1, &ivs)), bits(&changed));
}

#[test]
fn the_model_version_changes_with_every_value_written_into_the_model() {
    let mut sys = ModelHb::new(reference::rotor_3dof(), 5, 1).expect("system");
    let a = vec![0.0; sys.dof() * 11];
    let v0 = sys.model_version();
    sys.contacts_at(&a, 1.2).expect("contacts");
    assert_eq!(sys.model_version(), v0, "continuing in Omega writes nothing into the model");
    let c = sys.model().get(ModelParam::Damping(0, 0)) + 0.01;
    sys.set_parameter(ModelParam::Damping(0, 0), 1.2);
    sys.contacts_at(&a, 2.0 * c).expect("contacts");
    let v1 = sys.model_version();
    assert_ne!(v1, v0);
    sys.contacts_at(&a, 2.0 * c).expect("contacts");
    assert_eq!(sys.model_version(), v1, "the same value again changes nothing");
    sys.contacts_at(&a, 3.0 * c).expect("contacts");
    assert_ne!(sys.model_version(), v1);
}
