//! The dimensionless reference models of the generic path's benchmarks and
//! regression tests, in one place so that every bench and test means the same
//! model: an idler-type pair of meshes (2 coordinates) and a rotor on two
//! bearings with clearance and a mesh (3 coordinates). Every element has
//! `k_e = 1`, `c_e = 0.02` and one stiffness harmonic `eps cos(tau + phase)`.

use crate::model::{Element, Model, StiffnessHarmonic};

fn element(name: &str, direction: Vec<f64>, gap: f64, eps: f64, phase: f64) -> Element {
    Element {
        name: name.into(),
        direction,
        stiffness: 1.0,
        gap,
        damping: 0.02,
        stiffness_harmonics: vec![StiffnessHarmonic { harmonic: 1, eps, phase }],
        ste: vec![],
    }
}

/// Two meshes (`mesh1`, `mesh2`, half-gap 1, `eps = 0.1`, a phase 1 apart)
/// under the load `(0.6, 0.6)`, mass `[[2/3, 1/3], [1/3, 2/3]]`.
pub fn idler_2dof() -> Model {
    Model {
        mass: vec![vec![2.0 / 3.0, 1.0 / 3.0], vec![1.0 / 3.0, 2.0 / 3.0]],
        damping: vec![],
        stiffness: vec![],
        load: vec![0.6, 0.6],
        forcing: vec![],
        elements: vec![
            element("mesh1", vec![1.0, 0.0], 1.0, 0.1, 0.0),
            element("mesh2", vec![0.0, 1.0], 1.0, 0.1, 1.0),
        ],
        spur_mu: None,
    }
}

/// Bearings `bearing_p`, `bearing_g` (half-gap 0.4, constant stiffness) and a
/// `mesh` (half-gap 1, `eps = 0.1`) on masses `(1.5, 3, 1)`, load 0.05 on the third.
pub fn rotor_3dof() -> Model {
    Model {
        mass: vec![vec![1.5, 0.0, 0.0], vec![0.0, 3.0, 0.0], vec![0.0, 0.0, 1.0]],
        damping: vec![],
        stiffness: vec![],
        load: vec![0.0, 0.0, 0.05],
        forcing: vec![],
        elements: vec![
            element("bearing_p", vec![1.0, 0.0, 0.0], 0.4, 0.0, 0.0),
            element("bearing_g", vec![0.0, 1.0, 0.0], 0.4, 0.0, 0.0),
            element("mesh", vec![1.0, -1.0, 1.0], 1.0, 0.1, 0.0),
        ],
        spur_mu: None,
    }
}

/// [`idler_2dof`] lightly damped (`c_e = 0.01`), `mesh2`'s stiffness
/// variation `phase` after `mesh1`'s (modes 1 and sqrt 3; a quarter period,
/// `pi / 2`, gives the Neimark-Sacker points bounding a combination resonance).
pub fn idler_2dof_light(phase: f64) -> Model {
    let mut m = idler_2dof();
    m.elements.iter_mut().for_each(|e| e.damping = 0.01);
    m.elements[1].stiffness_harmonics[0].phase = phase;
    m
}

/// The idler-type model with a supercritical Neimark-Sacker point (Omega
/// 2.3865): [`idler_2dof_light`] a quarter period apart with a transmission
/// error `0.6 cos tau` on `mesh1` (which then loses contact once per period).
pub fn torus_2dof() -> Model {
    let mut m = idler_2dof_light(std::f64::consts::FRAC_PI_2);
    m.elements[0].ste = vec![crate::model::SteHarmonic { harmonic: 1, cos: 0.6, sin: 0.0 }];
    m
}
