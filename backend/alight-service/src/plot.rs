//! `alight plot`: a flight log drawn in the paper's style: the control signals over time on a
//! background coloured by mode, with vertical lines at events.
//!
//! Two panels share the time axis: forward / right / up velocity (m/s) above, yaw rate (deg/s)
//! below. Mode colours are the dashboard's (`web/js/modes.js`). Text needs a TrueType font;
//! plotters draws it with its pure-Rust `ab_glyph` backend from a font file (DejaVu Sans from
//! Debian's `fonts-dejavu-core` by default). Without a font file the figure is drawn without
//! text rather than failing.

use alight_core::Mode;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Where the font is looked for when none is given.
pub const DEFAULT_FONTS: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Why a flight could not be plotted.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot read {path}: {source}")]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}: {reason}")]
    Parse {
        path: PathBuf,
        line: usize,
        reason: String,
    },
    #[error("{path}: no control ticks in the log")]
    Empty { path: PathBuf },
    #[error("drawing {path}: {reason}")]
    Draw { path: PathBuf, reason: String },
}

/// One tick as the figure needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    pub mode: Mode,
    /// forward, right, up (m/s), yaw (deg/s).
    pub command: [f64; 4],
    /// The `kind` of each event of the tick, mode changes left out (the background shows them).
    pub events: Vec<String>,
}

impl Sample {
    /// A tick drawn from a policy's command (no events).
    pub fn of_command(time_s: f64, c: &alight_core::Command) -> Sample {
        let v = c.velocity;
        Sample {
            time_s,
            mode: c.mode,
            command: [v.forward_mps, v.right_mps, v.up_mps, v.yaw_rate_dps],
            events: Vec::new(),
        }
    }
}

/// Read a flight log (JSON lines of tick records).
pub fn read_flight(path: &Path) -> Result<Vec<Sample>, PlotError> {
    let text = crate::recorder::read_complete_lines(path).map_err(|source| PlotError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_flight(&text).map_err(|(line, reason)| PlotError::Parse {
        path: path.to_path_buf(),
        line,
        reason,
    })
}

/// What a plot reads of a flight log's line: the first line may be the flight's header
/// (`alight_autopilot::FlightHeader`, the one line with a `version`); every other is a tick.
#[derive(Deserialize)]
struct HeaderProbe {
    version: Option<serde_json::Value>,
}

/// What a plot reads of one tick's line (the record's fields it draws; the rest is ignored).
#[derive(Deserialize)]
struct TickLine {
    time_s: f64,
    #[serde(deserialize_with = "named_mode")]
    mode: Mode,
    command: CommandLine,
    #[serde(default)]
    events: Vec<EventLine>,
}

/// A mode, its error naming the field (serde's names the value only).
fn named_mode<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Mode, D::Error> {
    Mode::deserialize(d).map_err(|e| serde::de::Error::custom(format!("`mode`: {e}")))
}

#[derive(Deserialize)]
struct CommandLine {
    forward: f64,
    right: f64,
    up: f64,
    yaw: f64,
}

/// An event by its `kind` (and an operator event's `action`).
#[derive(Deserialize)]
struct EventLine {
    kind: String,
    action: Option<String>,
}

impl EventLine {
    /// The event line's label; mode changes are drawn as the background instead.
    fn label(self) -> Option<String> {
        match (self.kind.as_str(), self.action) {
            ("mode_changed", _) => None,
            ("operator", Some(action)) => Some(format!("operator {action}")),
            _ => Some(self.kind),
        }
    }
}

/// Parse JSON lines; errors carry the 1-based line number.
pub fn parse_flight(text: &str) -> Result<Vec<Sample>, (usize, String)> {
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let err = |reason: String| (i + 1, reason);
        if out.is_empty() {
            let probe: HeaderProbe =
                serde_json::from_str(line).map_err(|e| err(format!("not a JSON object: {e}")))?;
            if probe.version.is_some() {
                continue;
            }
        }
        let tick: TickLine =
            serde_json::from_str(line).map_err(|e| err(format!("not a tick record: {e}")))?;
        let c = tick.command;
        out.push(Sample {
            time_s: tick.time_s,
            mode: tick.mode,
            command: [c.forward, c.right, c.up, c.yaw],
            events: tick
                .events
                .into_iter()
                .filter_map(EventLine::label)
                .collect(),
        });
    }
    Ok(out)
}

/// The dashboard's colour of each mode (`web/js/modes.js`; a test keeps the two equal).
pub fn mode_color(mode: Mode) -> RGBColor {
    let hex = match mode {
        Mode::Idle => 0xc8c8c8,
        Mode::StaticSearch => 0xfff06a,
        Mode::SearchDown => 0xffd23f,
        Mode::SearchUp => 0xffaa33,
        Mode::AimCamera => 0x8fd3ff,
        Mode::AimDrone => 0x4fb0ff,
        Mode::Approach => 0x35d0c8,
        Mode::YawAlignment => 0xd6a6ff,
        Mode::HorizontalAlignment => 0xb38cff,
        Mode::Descent => 0x8ee28e,
        Mode::Commit => 0x3fbf3f,
        Mode::Landed => 0x11661f,
        Mode::ZoomOut1 => 0xff9c9c,
        Mode::ZoomOut2 => 0xff7070,
        Mode::Ascent => 0xff8fcf,
        Mode::Aborted => 0xb00000,
    };
    RGBColor((hex >> 16) as u8, (hex >> 8) as u8, hex as u8)
}

/// Register the font once per process; `true` when text can be drawn.
fn font_ready(font: Option<&Path>) -> bool {
    static READY: OnceLock<bool> = OnceLock::new();
    *READY.get_or_init(|| {
        let candidates: Vec<PathBuf> = match font {
            Some(f) => vec![f.to_path_buf()],
            None => DEFAULT_FONTS.iter().map(PathBuf::from).collect(),
        };
        for path in candidates {
            if let Ok(bytes) = std::fs::read(&path) {
                // plotters keeps fonts for the process's lifetime; leaking the one file is the
                // price of its `&'static` API.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        tracing::warn!("no usable font found: the plot is drawn without text");
        false
    })
}

/// What was drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotSummary {
    pub ticks: usize,
    pub duration_s: f64,
    pub events: usize,
    pub text: bool,
}

/// Draw `samples` into a PNG at `out`.
pub fn draw(
    samples: &[Sample],
    out: &Path,
    size: (u32, u32),
    font: Option<&Path>,
) -> Result<PlotSummary, PlotError> {
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Err(PlotError::Empty {
            path: out.to_path_buf(),
        });
    };
    let text = font_ready(font);
    let draw_err = |reason: String| PlotError::Draw {
        path: out.to_path_buf(),
        reason,
    };
    let (t0, t1) = (first.time_s, last.time_s.max(first.time_s + 1e-3));
    let root = BitMapBackend::new(out, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
    let caption = "alight flight: control signals by mode";
    let events = draw_flight(&root, samples, (t0, t1), caption, text).map_err(draw_err)?;
    root.present().map_err(|e| draw_err(e.to_string()))?;
    Ok(PlotSummary {
        ticks: samples.len(),
        duration_s: t1 - t0,
        events,
        text,
    })
}

/// Draw two flights over the same ticks one above the other, each named (`alight replay
/// --plot`: the recorded commands and the replayed policy's).
pub fn draw_comparison(
    flights: [(&str, &[Sample]); 2],
    out: &Path,
    size: (u32, u32),
    font: Option<&Path>,
) -> Result<PlotSummary, PlotError> {
    let times = flights.iter().flat_map(|(_, s)| s.iter().map(|s| s.time_s));
    let (t0, t1) = times.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), t| {
        (lo.min(t), hi.max(t))
    });
    if flights.iter().all(|(_, s)| s.is_empty()) {
        return Err(PlotError::Empty {
            path: out.to_path_buf(),
        });
    }
    let t1 = t1.max(t0 + 1e-3);
    let text = font_ready(font);
    let draw_err = |reason: String| PlotError::Draw {
        path: out.to_path_buf(),
        reason,
    };
    let root = BitMapBackend::new(out, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
    let halves = root.split_evenly((2, 1));
    let mut events = 0;
    for (area, (name, samples)) in halves.iter().zip(flights) {
        let caption = format!("{name}: control signals by mode");
        events += draw_flight(area, samples, (t0, t1), &caption, text).map_err(draw_err)?;
    }
    root.present().map_err(|e| draw_err(e.to_string()))?;
    Ok(PlotSummary {
        ticks: flights[0].1.len(),
        duration_s: t1 - t0,
        events,
        text,
    })
}

/// One flight's two panels (velocity above, yaw rate below) over `t0..t1` on `area`; the
/// number of events drawn.
fn draw_flight<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    samples: &[Sample],
    (t0, t1): (f64, f64),
    caption: &str,
    text: bool,
) -> Result<usize, String> {
    let (top, bottom) = area.split_vertically(area.dim_in_pixel().1 * 62 / 100);
    let velocity = samples
        .iter()
        .flat_map(|s| s.command[..3].iter().copied())
        .fold(0.5_f64, |m, v| m.max(v.abs()))
        * 1.1;
    let yaw = samples
        .iter()
        .map(|s| s.command[3].abs())
        .fold(5.0_f64, f64::max)
        * 1.1;
    let panels = [
        (&top, -velocity..velocity, "velocity (m/s)", 0..3),
        (&bottom, -yaw..yaw, "yaw rate (deg/s)", 3..4),
    ];
    let series_colors = [
        RGBColor(0, 90, 200),
        RGBColor(220, 60, 0),
        BLACK,
        RGBColor(120, 0, 160),
    ];
    let series_names = ["forward", "right", "up", "yaw"];
    let mut event_count = 0;
    for (area, y_range, y_desc, series) in panels {
        let (y_lo, y_hi) = (y_range.start, y_range.end);
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(12)
            .x_label_area_size(if text { 30 } else { 0 });
        builder.y_label_area_size(if text { 60 } else { 0 });
        if text && series.start == 0 {
            builder.caption(caption, ("sans-serif", 20));
        }
        let mut chart = builder
            .build_cartesian_2d(t0..t1, y_range)
            .map_err(|e| e.to_string())?;
        // Mode background: one band per run of the same mode.
        let mut start = 0;
        for i in 1..=samples.len() {
            if i == samples.len() || samples[i].mode != samples[start].mode {
                let x0 = samples[start].time_s;
                let x1 = samples.get(i).map_or(t1, |s| s.time_s);
                let color = mode_color(samples[start].mode).mix(0.35).filled();
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(x0, y_lo), (x1, y_hi)],
                        color,
                    )))
                    .map_err(|e| e.to_string())?;
                // Name the band where there is room (top panel only).
                if text && series.start == 0 && (x1 - x0) / (t1 - t0) > 0.05 {
                    let label = samples[start].mode.as_str();
                    let at = (x0 + (t1 - t0) * 0.003, y_hi - (y_hi - y_lo) * 0.02);
                    chart
                        .draw_series(std::iter::once(Text::new(label, at, ("sans-serif", 12))))
                        .map_err(|e| e.to_string())?;
                }
                start = i;
            }
        }
        let mut mesh = chart.configure_mesh();
        mesh.light_line_style(WHITE.mix(0.0));
        if text {
            mesh.x_desc("time (s)").y_desc(y_desc);
        } else {
            mesh.x_labels(0).y_labels(0);
        }
        mesh.draw().map_err(|e| e.to_string())?;
        // Events: vertical lines.
        for s in samples.iter().filter(|s| !s.events.is_empty()) {
            if series.start == 0 {
                event_count += s.events.len();
            }
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(s.time_s, y_lo), (s.time_s, y_hi)],
                    RGBColor(60, 60, 60).stroke_width(1),
                )))
                .map_err(|e| e.to_string())?;
        }
        for k in series {
            let color = series_colors[k];
            let line = chart
                .draw_series(LineSeries::new(
                    samples.iter().map(|s| (s.time_s, s.command[k])),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
            if text {
                line.label(series_names[k]).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
            }
        }
        if text {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::LowerRight)
                .draw()
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(event_count)
}

/// Read `log` and draw it into `out` (PNG).
pub fn plot_flight(
    log: &Path,
    out: &Path,
    size: (u32, u32),
    font: Option<&Path>,
) -> Result<PlotSummary, PlotError> {
    let samples = read_flight(log)?;
    if samples.is_empty() {
        return Err(PlotError::Empty {
            path: log.to_path_buf(),
        });
    }
    draw(&samples, out, size, font)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(t: f64, mode: &str, fwd: f64, events: &str) -> String {
        format!(
            r#"{{"time_s":{t},"mode":"{mode}","command":{{"forward":{fwd},"right":0.1,"up":-0.5,"yaw":2.0}},"events":{events}}}"#
        )
    }

    #[test]
    fn parses_ticks_and_keeps_non_mode_events() {
        let text = [
            line(
                0.0,
                "static_search",
                0.0,
                r#"[{"kind":"operator","action":"arm"}]"#,
            ),
            line(0.05, "approach", 1.5, r#"[{"kind":"mode_changed"}]"#),
            String::new(),
            line(0.10, "approach", 1.6, r#"[{"kind":"fault_raised"}]"#),
        ]
        .join("\n");
        let s = parse_flight(&text).expect("valid log");
        assert_eq!(s.len(), 3);
        assert_eq!(s[0].events, vec!["operator arm".to_string()]);
        assert!(s[1].events.is_empty());
        assert_eq!(s[2].command, [1.6, 0.1, -0.5, 2.0]);
        assert_eq!(s[2].mode, Mode::Approach);
    }

    #[test]
    fn bad_lines_name_their_number() {
        let text = format!("{}\n{{\"time_s\": 1}}\n", line(0.0, "idle", 0.0, "[]"));
        assert_eq!(parse_flight(&text).unwrap_err().0, 2);
        assert_eq!(parse_flight("nope").unwrap_err().0, 1);
        let bad_mode = line(0.0, "flying", 0.0, "[]");
        assert!(parse_flight(&bad_mode).unwrap_err().1.contains("mode"));
    }

    #[test]
    fn draws_a_png_with_mode_bands() {
        let dir = tempfile::tempdir().unwrap();
        let modes = [
            "static_search",
            "aim_camera",
            "approach",
            "descent",
            "landed",
        ];
        let text: Vec<String> = (0..200)
            .map(|i| {
                let t = i as f64 * 0.05;
                let ev = if i == 100 {
                    r#"[{"kind":"abort"}]"#
                } else {
                    "[]"
                };
                line(t, modes[i / 40], (t / 3.0).sin(), ev)
            })
            .collect();
        let log = dir.path().join("f.jsonl");
        std::fs::write(&log, text.join("\n")).unwrap();
        let png = dir.path().join("f.png");
        let summary = plot_flight(&log, &png, (800, 500), None).expect("plot");
        assert_eq!(summary.ticks, 200);
        assert_eq!(summary.events, 1);
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5_000, "a real figure, {} bytes", bytes.len());
    }

    #[test]
    fn a_header_line_is_not_a_tick_and_two_flights_draw_one_above_the_other() {
        let text = [
            r#"{"version":1,"pads":[]}"#.to_string(),
            line(0.0, "approach", 1.0, "[]"),
            line(0.05, "descent", 0.5, "[]"),
        ]
        .join("\n");
        let samples = parse_flight(&text).expect("valid log");
        assert_eq!(samples.len(), 2);
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("both.png");
        let other = [Sample {
            mode: Mode::Approach,
            ..samples[1].clone()
        }];
        let summary = draw_comparison(
            [("recorded", &samples), ("replayed", &other)],
            &png,
            (600, 700),
            None,
        )
        .expect("plot");
        assert_eq!(summary.ticks, 2);
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        let empty: [(&str, &[Sample]); 2] = [("a", &[]), ("b", &[])];
        assert!(matches!(
            draw_comparison(empty, &png, (600, 700), None),
            Err(PlotError::Empty { .. })
        ));
    }

    #[test]
    fn each_mode_has_the_dashboards_colour() {
        // web/js/modes.js is the dashboard's table (indicator, diagram, chart backgrounds):
        // one line per mode, `{ id: 'wire_name', label: ..., color: '#rrggbb', ... }`.
        let js = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../web/js/modes.js"),
        )
        .expect("the dashboard's mode table");
        let mut listed = Vec::new();
        for line in js
            .lines()
            .map(str::trim)
            .filter(|l| l.starts_with("{ id: '"))
        {
            let field = |key: &str| {
                let start = line.find(&format!("{key}: '")).expect(key) + key.len() + 3;
                let len = line[start..].find('\'').expect("closing quote");
                line[start..start + len].to_string()
            };
            let (id, color) = (field("id"), field("color"));
            let rgb = u32::from_str_radix(color.trim_start_matches('#'), 16).expect("#rrggbb");
            listed.push((id, rgb));
        }
        let ours: Vec<(String, u32)> = Mode::ALL
            .iter()
            .map(|&m| {
                let RGBColor(r, g, b) = mode_color(m);
                (
                    m.as_str().to_string(),
                    u32::from(r) << 16 | u32::from(g) << 8 | u32::from(b),
                )
            })
            .collect();
        assert_eq!(
            listed, ours,
            "modes.js and plot.rs: every mode, in order, one colour"
        );
    }

    #[test]
    fn a_torn_last_line_is_left_out() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("t.jsonl");
        let whole = [0.0, 0.05, 0.1]
            .map(|t| line(t, "idle", 0.0, "[]"))
            .join("\n");
        let cut = line(0.15, "idle", 0.0, "[]");
        std::fs::write(&log, format!("{whole}\n{}", &cut[..cut.len() / 2])).unwrap();
        let samples = read_flight(&log).expect("the complete lines");
        assert_eq!(samples.len(), 3);
        assert_eq!(samples[2].time_s, 0.1);
        // A torn line in the middle is not a cut-off writer: the log is broken.
        std::fs::write(&log, format!("{}\n{whole}\n", &cut[..cut.len() / 2])).unwrap();
        assert!(matches!(
            read_flight(&log),
            Err(PlotError::Parse { line: 1, .. })
        ));
    }

    #[test]
    fn an_empty_log_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("e.jsonl");
        std::fs::write(&log, "\n").unwrap();
        let err = plot_flight(&log, &dir.path().join("e.png"), (400, 300), None).unwrap_err();
        assert!(matches!(err, PlotError::Empty { .. }));
    }
}
