//! Live-view decoding speed: synthetic H.264 gradual-decoder-refresh streams (libx264, like the
//! H20T's) at the H20T's two stream sizes, decoded by the same `H264Decoder` the vehicle uses.
//!
//! `cargo bench -p alight-psdk --bench decode`

use alight_psdk::video::synthetic::encode_gdr_stream;
use alight_psdk::video::H264Decoder;
use std::time::Instant;

fn main() {
    for (width, height, frames) in [(1920, 1080, 120), (640, 512, 240)] {
        let packets = match encode_gdr_stream(width, height, frames) {
            Ok(p) => p,
            Err(e) => {
                eprintln!("decode bench: cannot make a test stream: {e}");
                std::process::exit(1);
            }
        };
        let stream: Vec<u8> = packets.concat();
        let mut best = f64::INFINITY;
        let mut decoded = 0;
        for _ in 0..3 {
            let mut decoder = match H264Decoder::new() {
                Ok(d) => d,
                Err(e) => {
                    eprintln!("decode bench: {e}");
                    std::process::exit(1);
                }
            };
            let mut n = 0usize;
            let start = Instant::now();
            // 4 KiB chunks, roughly what the SDK's callback delivers.
            for chunk in stream.chunks(4096) {
                decoder.decode(chunk, &mut |p| {
                    let (_, bytes) = p.to_bytes();
                    std::hint::black_box(bytes);
                    n += 1;
                });
            }
            best = best.min(start.elapsed().as_secs_f64());
            decoded = n;
        }
        println!(
            "decode {width}x{height}: {decoded} pictures, {:.2} ms/picture, {:.0} pictures/s ({} KiB/picture of H.264)",
            best * 1e3 / decoded.max(1) as f64,
            decoded as f64 / best,
            stream.len() / 1024 / frames
        );
    }
}
