use ihbm::mdof_frc::trace_model;
use ihbm::{CurveOptions, ModelParam};
fn main() {
    let model = gearmodel::GearParams::baseline().to_model();
    let th: Option<usize> = std::env::args().nth(1).map(|s| s.parse().unwrap());
    let co = CurveOptions { harmonics: 11, monitor_threads: th, ..Default::default() };
    let t = std::time::Instant::now();
    for _ in 0..40 {
        trace_model(&model, ModelParam::Omega, f64::NAN, 0.2, 2.0, None, &co).unwrap();
    }
    println!("{:?}", t.elapsed() / 40);
}
