//! Writes the first frame of a scenario as a PNG, to look at what the detector sees.
//!
//! `cargo run -p alight-sim --example snapshot -- config/scenarios/antagonistic.toml out.png`

use alight_sim::{Hardware, Scenario, Sim};
use alight_vehicle::Vehicle;
use opencv::core::{Mat, Scalar, Vector, CV_8UC1};
use opencv::prelude::*;
use std::path::Path;
use std::time::Duration;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(scenario), Some(out)) = (args.next(), args.next()) else {
        return Err("usage: snapshot SCENARIO.toml OUT.png".into());
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let pads_dir = root.join("config/pads");
    let pads = alight_config::pad::load_pads_dir(&pads_dir, &pads_dir, "pads_dir")?;
    let scenario = Scenario::load(Path::new(&scenario))?;
    let layout = pads
        .get(&scenario.pad.id)
        .ok_or_else(|| format!("no pad `{}` in {}", scenario.pad.id, pads_dir.display()))?;
    let mut sim = Sim::new(&scenario, Hardware::h20t(), layout.clone())?;
    let frame = loop {
        if let Some(f) = sim.latest_frame() {
            break f;
        }
        if let Some(e) = sim.take_render_error() {
            return Err(e.into());
        }
        sim.advance(Duration::from_millis(10));
    };
    let mut mat = Mat::new_rows_cols_with_default(
        frame.height as i32,
        frame.width as i32,
        CV_8UC1,
        Scalar::all(0.0),
    )?;
    mat.data_bytes_mut()?.copy_from_slice(&frame.data);
    opencv::imgcodecs::imwrite(&out, &mat, &Vector::new())?;
    println!(
        "{}: {} {}x{} at {:?}",
        out, frame.sensor, frame.width, frame.height, frame.captured_at
    );
    Ok(())
}
