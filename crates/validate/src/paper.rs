//! The validate study's paragraph on a paper's published maxima: every
//! finding in it is computed from the solved responses and the published
//! values, so a config whose data say the opposite gets the opposite sentence.

use ihbm::GearParams;
use std::fmt::Write as _;

/// Relative difference below which a published value counts as reproduced.
pub const MATCH_REL: f64 = 0.01;

/// One solved frequency of a validate study with its published value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperRow {
    pub omega: f64,
    pub x_max: f64,
    pub x_min: f64,
    pub mean: f64,
    pub half_peak_to_peak: f64,
    /// The paper's published "amplitude" at `omega`.
    pub published: f64,
}

impl PaperRow {
    /// The candidate meanings of the paper's "amplitude", named, at this row.
    fn quantities(&self) -> [(&'static str, f64); 3] {
        let mean_free = (self.x_max - self.mean).max(self.mean - self.x_min);
        [("x_max", self.x_max), ("the mean-free amplitude", mean_free), ("half peak-to-peak", self.half_peak_to_peak)]
    }

    /// The first candidate quantity within [`MATCH_REL`] of the published value.
    fn reproduced_by(&self) -> Option<&'static str> {
        let close = |v: f64| (v - self.published).abs() <= MATCH_REL * self.published.abs();
        self.quantities().into_iter().find(|&(_, v)| close(v)).map(|(name, _)| name)
    }
}

/// `b + f0 / (1 + 2 |eps|)`: averaging the equation over a period bounds the
/// maximum of every periodic response below by it.
pub fn mean_load_bound(p: &GearParams) -> f64 {
    p.backlash + p.f0 / (1.0 + 2.0 * p.eps.abs())
}

fn omegas<'a>(rows: impl Iterator<Item = &'a PaperRow>) -> String {
    rows.map(|r| format!("{:.6}", r.omega)).collect::<Vec<_>>().join(", ")
}

/// The paragraph (ending in a blank line) for `rows`; empty without rows.
pub fn findings(p: &GearParams, rows: &[PaperRow]) -> String {
    if rows.is_empty() {
        return String::new();
    }
    let mut md = String::new();
    bound_sentences(&mut md, p, rows);
    reproduction_sentences(&mut md, rows);
    contact_sentence(&mut md, p, rows);
    md.push_str("\n\n");
    md
}

fn bound_sentences(md: &mut String, p: &GearParams, rows: &[PaperRow]) {
    let (bound, rest) = (mean_load_bound(p), p.backlash + p.f0);
    let _ = write!(
        md,
        "Averaging the equation gives x_max >= b + f0/(1 + 2 eps) = {bound:.4} for every periodic response; the static equilibrium is x = b + f0 = {rest:.4}. "
    );
    let below: Vec<_> = rows.iter().filter(|r| r.published < bound).collect();
    let below_rest = rows.iter().filter(|r| r.published < rest).count();
    let n = rows.len();
    let _ = match below.len() {
        0 => write!(md, "No published value lies below the bound"),
        k if k == n => write!(md, "Every published value lies below the bound"),
        k => write!(md, "{k} of {n} published values lie below the bound (Omega = {})", omegas(below.iter().copied())),
    };
    let _ = match below_rest {
        0 => write!(md, ", and none below the static equilibrium"),
        k if k == n => write!(md, ", and every one below the static equilibrium"),
        k => write!(md, ", and {k} of {n} below the static equilibrium"),
    };
    let _ = if below.is_empty() {
        write!(md, ". ")
    } else {
        write!(md, ": no periodic response of this model has such a maximum. ")
    };
}

fn reproduction_sentences(md: &mut String, rows: &[PaperRow]) {
    md.push_str("The paper does not say which quantity its \"amplitude\" is (x_max, a mean-free amplitude, or half peak-to-peak); the table reports x_max, the mean and half peak-to-peak. ");
    let matched: Vec<_> = rows.iter().filter_map(|r| r.reproduced_by().map(|q| (r, q))).collect();
    if matched.is_empty() {
        let _ = write!(
            md,
            "None of the published values is within {}% of any of these quantities: under this model the paper's values are not reproduced. ",
            MATCH_REL * 100.0
        );
        return;
    }
    let list = matched.iter().map(|(r, q)| format!("Omega = {:.6} ({q})", r.omega)).collect::<Vec<_>>().join(", ");
    let _ = write!(
        md,
        "{} of {} published values are reproduced within {}%: {list}. ",
        matched.len(),
        rows.len(),
        MATCH_REL * 100.0
    );
}

fn contact_sentence(md: &mut String, p: &GearParams, rows: &[PaperRow]) {
    let lost: Vec<_> = rows.iter().filter(|r| r.x_min <= p.backlash).collect();
    let _ = if lost.is_empty() {
        write!(md, "At all these frequencies the response stays in drive-side contact (x_min > b), so the model is linear there and IHBM is exact up to truncation.")
    } else if lost.len() == rows.len() {
        write!(md, "At all these frequencies the teeth lose contact (x_min <= b), so the model is nonlinear there.")
    } else {
        write!(
            md,
            "The teeth lose contact (x_min <= b) at Omega = {}, where the model is nonlinear; elsewhere the response stays in drive-side contact.",
            omegas(lost.iter().copied())
        )
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(omega: f64, x_max: f64, x_min: f64, published: f64) -> PaperRow {
        let mean = 0.5 * (x_max + x_min);
        PaperRow { omega, x_max, x_min, mean, half_peak_to_peak: 0.5 * (x_max - x_min), published }
    }

    #[test]
    fn the_paper_table_under_the_baseline() {
        // the baseline values at Omega = 1/4, 1/3, 1/2 and the paper's Table 1
        let p = GearParams::baseline();
        let rows = [row(0.25, 2.038, 1.76, 1.254), row(1.0 / 3.0, 2.4856, 1.31, 1.189), row(0.5, 2.7268, 1.07, 1.102)];
        let t = findings(&p, &rows);
        assert!(t.contains("Every published value lies below the bound, and every one below the static"), "{t}");
        assert!(t.contains("no periodic response of this model has such a maximum"), "{t}");
        assert!(t.contains("None of the published values is within 1%"), "{t}");
        assert!(t.contains("stays in drive-side contact (x_min > b)"), "{t}");
    }

    #[test]
    fn data_that_say_the_opposite_get_the_opposite_sentences() {
        let p = GearParams::baseline();
        // published values above the bound, one of them equal to the computed x_max,
        // and a response that loses contact
        let rows = [row(1.0, 3.0, 0.5, 3.01), row(1.2, 2.5, 1.5, 9.0)];
        let t = findings(&p, &rows);
        assert!(t.contains("No published value lies below the bound, and none below the static"), "{t}");
        assert!(!t.contains("Every published value"), "{t}");
        assert!(!t.contains("no periodic response of this model"), "{t}");
        assert!(t.contains("1 of 2 published values are reproduced within 1%: Omega = 1.000000 (x_max)"), "{t}");
        assert!(t.contains("The teeth lose contact (x_min <= b) at Omega = 1.000000"), "{t}");
        assert!(!t.contains("stays in drive-side contact (x_min > b), so"), "{t}");
        // a mix below the bound, every response losing contact
        let rows = [row(1.0, 3.0, 0.5, 1.0), row(1.1, 2.5, -1.5, 2.0)];
        let t = findings(&p, &rows);
        assert!(t.contains("1 of 2 published values lie below the bound (Omega = 1.000000), and 1 of 2 below"), "{t}");
        assert!(t.contains("At all these frequencies the teeth lose contact"), "{t}");
    }

    /// Through the study: a contact-loss frequency with a published value above the bound.
    #[test]
    fn the_validate_study_reports_what_its_data_say() {
        let text = "[model]\n[[study]]\nkind = \"validate\"\nname = \"v\"\nomegas = [1.0]\nrel_error = 1e-3\npaper_max = [3.0]\n";
        let v = crate::config::Config::parse(text, "inline.toml").unwrap();
        let md = crate::studies::run_study(&v, &v.config.studies[0]).unwrap().markdown;
        assert!(!md.contains("every published value lies below"), "{md}");
        assert!(!md.contains("stays in drive-side contact"), "{md}");
        assert!(md.contains("No published value lies below the bound"), "{md}");
        assert!(md.contains("At all these frequencies the teeth lose contact"), "{md}");
    }

    #[test]
    fn no_published_values_no_paragraph() {
        assert!(findings(&GearParams::baseline(), &[]).is_empty());
    }
}
