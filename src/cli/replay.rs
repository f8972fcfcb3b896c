//! `deligrasp replay`: summarise, plot and re-verify a recorded run.

use std::path::{Path, PathBuf};

use clap::Args;
use deligrasp_core::controller::{GraspReport, Phase};
use deligrasp_log::live::{LiveServer, SPEEDS};
use deligrasp_log::replay::Verification;
use deligrasp_log::{Recording, Run};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::live::LiveArgs;
use crate::verify::verify_run;
use crate::Error;

/// Arguments of `deligrasp replay`.
#[derive(Debug, Args)]
#[command(after_help = "\
Examples:
  deligrasp replay runs/20250101T120000.000Z_raspberry.mcap
  deligrasp replay run.mcap --plot run.svg --verify
  deligrasp replay run.mcap --json
  deligrasp replay run.mcap --live --live-wait 30 --speed 0.5

Reading a log checks it: every CRC it has (the data section's in DataEnd, each chunk's,
each attachment's, the summary's in the footer; a CRC of 0 means the writer did not
compute it) and, where no CRC reaches (the DataEnd record, the footer's CRC, the closing
magic), its structure. A mismatch is an error naming the record (exit 1). A file cut
short is read up to its last complete chunk (TRUNCATED). No length the file declares is
trusted: files of at most 1 GiB, chunks of at most 64 MiB decompressed, and 8 MiB plus
64 times the file's size for all its chunks together.

--verify prints what the file's checks found, then re-runs the controller on the
recorded sensor samples and checks that it issues the same commands and reaches the same
report (exit 1 and the first difference if not); for simulated runs it also re-runs the
simulation from the recorded seed, config and object and checks that the run reproduces
exactly, the plan too when the request can be planned here without an LLM (its own
estimates, the catalog, or the property cache the recorded config names, keyed by its
model). It never asks an LLM, whatever the recorded config names. A run that was
interrupted (killed, cut short, stopped by Ctrl-C: no outcome recorded, or one that says
so) is compared up to where its recording ends, and the output says so (\"same up to
t = 2.24 s, where the recording ends (the run was interrupted)\"); a finished run that
differs is DIFFERENT.

--live serves the log to Foxglove once the summary is printed: every channel with its
schema, every message with its recorded bytes and log time, in log-time order, paced as
it was recorded (--speed X: X times as fast). A viewer sees what it would see watching
`grasp --live` of the same run. A stop signal ends the playback (exit 1).")]
pub struct ReplayArgs {
    /// The run log (MCAP) to read.
    pub file: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Plot contact force, force limit and aperture over time (phase changes dashed,
    /// slip responses marked), and force against compression, to OUT.svg or OUT.png.
    #[arg(long, value_name = "OUT")]
    pub plot: Option<PathBuf>,
    /// Say what the file's CRCs showed, then re-run the controller on the recorded
    /// samples and compare.
    #[arg(long)]
    pub verify: bool,
    #[command(flatten)]
    pub live: LiveArgs,
    /// With --live: play X times as fast as the run was recorded (0.001 to 1000)
    /// [default: 1, the recorded pace].
    #[arg(
        long,
        value_name = "X",
        default_value_t = 1.0,
        hide_default_value = true,
        requires = "live",
        allow_hyphen_values = true,
        value_parser = parse_speed
    )]
    pub speed: f64,
}

/// `--speed X`: a factor within [`SPEEDS`].
fn parse_speed(text: &str) -> Result<f64, String> {
    super::live::number_within(text, &SPEEDS).ok_or_else(|| {
        format!(
            "{text:?} is not a speed from {} to {} (1: as recorded)",
            SPEEDS.start(),
            SPEEDS.end()
        )
    })
}

/// Reads, summarises, plots and verifies; returns the exit code.
pub fn run(args: &ReplayArgs) -> Result<u8, Error> {
    // The reader's message starts with the file.
    let log_error = |e: deligrasp_log::LogError| Error::Log(e.to_string());
    let bytes = deligrasp_log::read_log_file(&args.file).map_err(log_error)?;
    let run = Run::from_bytes(&bytes, &args.file).map_err(log_error)?;
    for w in &run.warnings {
        errln!("warning: {w}");
    }
    if let Some(out) = &args.plot {
        plot(&run, out)?;
    }
    let checks = if args.verify {
        Some(verify_run(&run, &args.file)?)
    } else {
        None
    };
    let passed = checks
        .as_ref()
        .is_none_or(|c| c.iter().all(|(_, v)| v.passed()));
    if args.json {
        let report = run.outcome.as_ref().and_then(|o| o.report.as_ref());
        let verify = match &checks {
            Some(c) => Some(
                c.iter()
                    .map(|(name, v)| {
                        Ok(json_doc! {"check": name, "passed": v.passed(), "result": v})
                    })
                    .collect::<Result<Vec<_>, Error>>()?,
            ),
            None => None,
        };
        let doc = json_doc! {
            "file": args.file.display().to_string(),
            "truncated": run.truncated,
            "integrity": run.integrity,
            "warnings": run.warnings,
            "description": run.metadata.as_ref().map(|m| &m.description),
            "gripper": run.metadata.as_ref().map(|m| &m.gripper),
            "seed": run.metadata.as_ref().and_then(|m| m.seed),
            "plan": run.plan,
            "outcome": run.outcome,
            "measured_k_n_per_m": report.and_then(GraspReport::measured_k_n_per_m),
            "counts": serde_json::json!({"commands": run.commands.len(),
                "samples": run.samples.len(), "steps": run.steps.len()}),
            "bus_counters": run.bus_counters.last(),
            "recorder": run.recorder,
            "plot": args.plot.as_ref().map(|p| p.display().to_string()),
            "verify": verify,
        };
        super::print_json(&doc)?;
    } else {
        print_summary(&run, &args.file);
        if let Some(out) = &args.plot {
            outln!("plot    {}", out.display());
        }
        if checks.is_some() {
            outln!("verify  file: {}", run.integrity.summary());
        }
        for (name, v) in checks.iter().flatten() {
            print_check(name, v);
        }
    }
    let played = match args.live.addr {
        Some(_) => {
            let recording = Recording::from_bytes(&bytes, &args.file).map_err(log_error)?;
            play(args, &recording)?
        }
        None => true,
    };
    Ok(if passed && played {
        super::EXIT_OK
    } else {
        super::EXIT_ERROR
    })
}

/// `--live`: serves `recording` to Foxglove, paced by `--speed`; `false` when a stop
/// signal cut it short.
fn play(args: &ReplayArgs, recording: &Recording) -> Result<bool, Error> {
    let stop = crate::interrupt::stop_request();
    let stopped = || stop.is_requested();
    let Some(server) = args
        .live
        .start(|addr| LiveServer::for_recording(addr, recording))?
    else {
        return Ok(true);
    };
    args.live.wait(&server, &stopped);
    let span_s = recording.span_ns() as f64 * 1e-9;
    errln!(
        "live    playing {} messages on {} topics, {:.2} s of log time at {}x",
        recording.messages.len(),
        recording.channels.len(),
        span_s,
        args.speed
    );
    let played = server.play(recording, args.speed, &stopped);
    errln!(
        "live    {} messages sent to subscribers{}",
        played.messages_sent,
        if played.stopped {
            format!(
                "; stopped by {}",
                crate::interrupt::received().unwrap_or("a stop signal")
            )
        } else {
            String::new()
        }
    );
    args.live.finish(Some(server), &stopped);
    Ok(!played.stopped)
}

fn print_check(name: &str, v: &Verification) {
    match (&v.first_difference, v.recorded_until_s) {
        (None, None) => outln!(
            "verify  {name}: same {} commands from {} of {} samples",
            v.commands_replayed,
            v.samples_used,
            v.samples_recorded
        ),
        (None, Some(t_s)) => outln!(
            "verify  {name}: same up to t = {t_s:.2} s, where the recording ends (the run was \
             interrupted): {} commands, {} samples",
            v.commands_recorded,
            v.samples_recorded
        ),
        (Some(d), _) => outln!("verify  {name}: DIFFERENT: {d}"),
    }
}

fn print_summary(run: &Run, file: &Path) {
    outln!("file    {}", file.display());
    if run.truncated {
        outln!("        TRUNCATED: read up to the last complete chunk");
    }
    print_metadata(run);
    print_plan(run);
    outln!(
        "data    {} commands, {} samples, {} steps over {:.2} s",
        run.commands.len(),
        run.samples.len(),
        run.steps.len(),
        run.last_sample_t_s()
    );
    print_outcome(run);
    print_arm(run);
    print_health(run);
}

/// How far the arm carried the tool, where there was one.
fn print_arm(run: &Run) {
    let z_mm = run.arm.iter().map(|a| a.position_mm[2]);
    let (Some(first), Some(last)) = (z_mm.clone().next(), z_mm.clone().next_back()) else {
        return;
    };
    let top = z_mm.fold(first, f64::max);
    outln!(
        "arm     {} readings: the tool rose {:.1} mm and ended {:+.1} mm from where it started",
        run.arm.len(),
        top - first,
        last - first
    );
}

fn print_metadata(run: &Run) {
    if let Some(m) = &run.metadata {
        let seed = m.seed.map(|s| format!(", seed {s}")).unwrap_or_default();
        outln!(
            "run     {:?} ({}), strategy {}, gripper {}{seed}, started {}",
            m.description,
            m.verb,
            m.strategy,
            m.gripper,
            m.started_utc
        );
    }
}

fn print_plan(run: &Run) {
    if let Some(p) = &run.plan {
        let e = &p.estimates;
        outln!(
            "plan    mass {} g, mu {}, k {} N/m, width {} mm, dx {} mm ({})",
            e.mass_g,
            e.friction_coefficient,
            e.k_n_per_m,
            e.width_mm,
            e.dx_mm,
            p.source
        );
        outln!(
            "        target {:.3} N (required {:.3} N), dF {:.3} N, start {:.1} mm, {} clamps{}",
            p.params.target_force_n,
            p.params.required_force_n,
            p.params.df_n,
            p.params.start_aperture_mm,
            p.params.clamps.len(),
            if p.params.feasible {
                ""
            } else {
                ", INFEASIBLE"
            }
        );
    }
}

fn print_outcome(run: &Run) {
    match &run.outcome {
        Some(o) => match &o.report {
            Some(r) => print_report(r),
            None => outln!(
                "outcome ERROR: {}{}",
                o.error.as_deref().unwrap_or("unknown"),
                if o.interrupted { " (interrupted)" } else { "" }
            ),
        },
        None => outln!("outcome none recorded (the run was cut short)"),
    }
}

fn print_report(r: &GraspReport) {
    outln!(
        "outcome {}: final aperture {:.2} mm, force limit {:.3} N, contact {:.3} N",
        r.outcome.name().to_uppercase(),
        r.final_aperture_mm,
        r.applied_force_n,
        r.final_contact_force_n
    );
    match r.stiffness {
        Some(s) => outln!(
            "        measured k {:.1} N/m ({} samples), k_max {:.1} N/m",
            s.k_n_per_m,
            s.samples,
            s.k_max_n_per_m
        ),
        None => outln!("        measured k: not enough samples"),
    }
    outln!(
        "        time {:.2} s closing + {:.2} s hold = {:.2} s",
        r.timings.closing_s,
        r.timings.hold_s,
        r.timings.total_s
    );
}

/// The bus's, the servos' and the recorder's troubles, where there were any.
fn print_health(run: &Run) {
    if let Some(b) = run.bus_counters.last() {
        let c = &b.counters;
        outln!(
            "bus     {}: sent {}, received {}, retried {}, timed out {}, bad checksum {}, servo errors {}",
            b.port, c.sent, c.received, c.retried, c.timed_out, c.bad_checksum, c.servo_errors
        );
    }
    if !run.servo_errors.is_empty() {
        outln!("servo   {} error reports", run.servo_errors.len());
    }
    if let Some(r) = &run.recorder {
        if r.dropped_messages > 0 {
            outln!(
                "log     {} messages dropped while recording",
                r.dropped_messages
            );
        }
    }
}

/// Registers a system font for plot text if one is found; `false`: draw without text.
fn register_font() -> bool {
    static FONT: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FONT.get_or_init(|| {
        let candidates = [
            std::env::var("DELIGRASP_PLOT_FONT").ok(),
            Some("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf".into()),
            Some("/usr/share/fonts/TTF/DejaVuSans.ttf".into()),
            Some("/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf".into()),
        ];
        let explicit = std::env::var_os("DELIGRASP_PLOT_FONT").is_some();
        for path in candidates.into_iter().flatten() {
            if let Ok(bytes) = std::fs::read(&path) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
            if explicit {
                // An explicit font that cannot be used means: no text.
                return false;
            }
        }
        false
    })
}

fn plot(run: &Run, out: &Path) -> Result<(), Error> {
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_lowercase);
    let size = (1000u32, 900u32);
    let text = register_font();
    let failed = |e: String| {
        Error::Io(std::io::Error::other(format!(
            "{}: plotting failed: {e}",
            out.display()
        )))
    };
    match ext.as_deref() {
        Some("svg") => {
            let root = SVGBackend::new(out, size).into_drawing_area();
            draw(run, &root, text).map_err(failed)?;
            root.present().map_err(|e| failed(e.to_string()))
        }
        Some("png") => {
            let root = BitMapBackend::new(out, size).into_drawing_area();
            draw(run, &root, text).map_err(failed)?;
            root.present().map_err(|e| failed(e.to_string()))
        }
        _ => Err(Error::Invalid {
            field: "--plot",
            hint: format!("{}: needs a file ending in .svg or .png", out.display()),
        }),
    }
}

fn draw<DB: DrawingBackend>(
    run: &Run,
    root: &DrawingArea<DB, plotters::coord::Shift>,
    text: bool,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (top, bottom) = root.split_vertically(480);
    draw_over_time(run, &top, text)?;
    draw_force_over_compression(run, &bottom, text)
}

/// The largest finite value of `values`, at least `floor`: a damaged log's "Infinity"
/// must not become an axis range.
fn finite_max(values: impl Iterator<Item = f64>, floor: f64) -> f64 {
    values.filter(|v| v.is_finite()).fold(floor, f64::max)
}

/// The `(x, y)` pairs of `points` where both are finite.
fn finite_points(points: impl Iterator<Item = (f64, f64)>) -> impl Iterator<Item = (f64, f64)> {
    points.filter(|(x, y)| x.is_finite() && y.is_finite())
}

/// A legend entry: a short line in `color`.
fn legend_line(color: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new([(x, y), (x + 20, y)], color)
}

/// The chart of [`draw_over_time`]: force (N) on the left axis, aperture (mm) on the right.
type OverTimeChart<'a, DB> = plotters::chart::DualCoordChartContext<
    'a,
    DB,
    Cartesian2d<RangedCoordf64, RangedCoordf64>,
    Cartesian2d<RangedCoordf64, RangedCoordf64>,
>;

/// Contact force and force limit (N, left axis) and aperture (mm, right axis) over time.
fn draw_over_time<DB: DrawingBackend>(
    run: &Run,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    text: bool,
) -> Result<(), String> {
    let samples = &run.samples;
    let t_max = finite_max(samples.iter().map(|s| s.t_s), 1e-3);
    let f_max = finite_max(
        samples
            .iter()
            .map(|s| s.contact_force_n.max(s.force_limit_n)),
        0.1,
    ) * 1.1;
    let a_max = finite_max(samples.iter().map(|s| s.aperture_mm), 1.0) * 1.05;
    let mut chart = over_time_chart(run, area, text, (t_max, f_max, a_max))?;
    draw_over_time_series(&mut chart, run, text)?;
    draw_events(&mut chart, run, text, f_max)?;
    if text {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The over-time chart's frame: caption, mesh and both axes (without text when no
/// font could be found).
fn over_time_chart<'a, DB: DrawingBackend>(
    run: &Run,
    area: &'a DrawingArea<DB, plotters::coord::Shift>,
    text: bool,
    (t_max, f_max, a_max): (f64, f64, f64),
) -> Result<OverTimeChart<'a, DB>, String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let label = |n: u32| if text { n } else { 0 };
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(15)
        .x_label_area_size(label(40))
        .y_label_area_size(label(60))
        .right_y_label_area_size(label(60));
    if text {
        let title = run.metadata.as_ref().map_or("run".to_string(), |m| {
            format!("{}: {}", m.description, m.strategy)
        });
        builder.caption(
            format!("{title}: contact force and aperture over time"),
            ("sans-serif", 20),
        );
    }
    let mut chart = builder
        .build_cartesian_2d(0.0..t_max, 0.0..f_max)
        .map_err(e)?
        .set_secondary_coord(0.0..t_max, 0.0..a_max);
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc("t_s (gripper clock, s)").y_desc("force, N");
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw().map_err(e)?;
    if text {
        chart
            .configure_secondary_axes()
            .y_desc("aperture_mm")
            .draw()
            .map_err(e)?;
    }
    Ok(chart)
}

/// The over-time chart's lines, and their legend when there is text.
fn draw_over_time_series<'a, DB: DrawingBackend + 'a>(
    chart: &mut OverTimeChart<'a, DB>,
    run: &Run,
    text: bool,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let samples = &run.samples;
    let orange = RGBColor(255, 165, 0);
    let contact = chart
        .draw_series(LineSeries::new(
            finite_points(samples.iter().map(|s| (s.t_s, s.contact_force_n))),
            RED.stroke_width(2),
        ))
        .map_err(e)?;
    if text {
        contact.label("contact_force_n").legend(legend_line(RED));
    }
    let limit = chart
        .draw_series(LineSeries::new(
            finite_points(samples.iter().map(|s| (s.t_s, s.force_limit_n))),
            orange.stroke_width(1),
        ))
        .map_err(e)?;
    if text {
        limit.label("force_limit_n").legend(legend_line(orange));
    }
    let aperture = chart
        .draw_secondary_series(LineSeries::new(
            finite_points(samples.iter().map(|s| (s.t_s, s.aperture_mm))),
            BLUE.stroke_width(2),
        ))
        .map_err(e)?;
    if text {
        aperture.label("aperture_mm").legend(legend_line(BLUE));
    }
    Ok(())
}

/// A phase as the log spells it (`slip_response`), so the plot and Foxglove's State
/// Transitions name it alike.
fn phase_name(phase: Phase) -> String {
    serde_json::to_value(phase)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}

/// Where the sampled phase changes: the time and the new phase's name.
fn phase_changes(run: &Run) -> Vec<(f64, String)> {
    let mut changes = Vec::new();
    let mut last = None;
    for s in run.samples.iter().filter(|s| s.t_s.is_finite()) {
        if last != Some(s.phase) {
            last = Some(s.phase);
            changes.push((s.t_s, phase_name(s.phase)));
        }
    }
    changes
}

/// When the controller answered slip: each slip-response command's time and the force
/// limit it raised to.
fn slip_responses(run: &Run) -> Vec<(f64, f64)> {
    let slips = run
        .commands
        .iter()
        .filter(|c| c.phase == Phase::SlipResponse);
    finite_points(slips.map(|c| (c.t_s, c.force_limit_n))).collect()
}

/// Each phase change as a dashed vertical named by the new phase, and each slip response
/// as a triangle on the force limit: what Figure 5 of the paper marks.
fn draw_events<'a, DB: DrawingBackend + 'a>(
    chart: &mut OverTimeChart<'a, DB>,
    run: &Run,
    text: bool,
    f_max: f64,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let grey = RGBColor(110, 110, 110);
    for (t, name) in phase_changes(run) {
        let line = DashedLineSeries::new([(t, 0.0), (t, f_max)], 5, 4, grey.stroke_width(1));
        chart.draw_series(line).map_err(e)?;
        if text {
            let font = ("sans-serif", 14).into_font().color(&grey);
            let label = Text::new(format!(" {name}"), (t, f_max), font);
            chart.draw_series(std::iter::once(label)).map_err(e)?;
        }
    }
    let slips = slip_responses(run);
    let marks = chart
        .draw_series(
            slips
                .iter()
                .map(|&p| TriangleMarker::new(p, 8, MAGENTA.filled())),
        )
        .map_err(e)?;
    if text && !slips.is_empty() {
        marks
            .label("slip response (command)")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, MAGENTA.filled()));
    }
    Ok(())
}

/// Contact force against compression (mm past first contact) while closing: the
/// paper's Figure 5 kind of plot.
fn compression_points(run: &Run) -> Vec<(f64, f64)> {
    let threshold = run
        .metadata
        .as_ref()
        .and_then(|m| m.config.pointer("/controller/contact_threshold_n"))
        .and_then(|v| v.as_f64())
        .unwrap_or(0.05);
    let closing: Vec<_> = run
        .samples
        .iter()
        .filter(|s| matches!(s.phase, Phase::Close | Phase::Approach))
        .collect();
    let Some(at) = closing
        .iter()
        .find(|s| s.contact_force_n > threshold)
        .map(|s| s.aperture_mm)
    else {
        return Vec::new();
    };
    let compressed = closing.iter().filter(|s| s.aperture_mm <= at);
    finite_points(compressed.map(|s| (at - s.aperture_mm, s.contact_force_n))).collect()
}

/// The points of [`compression_points`], and the measured stiffness as a line through
/// their mean.
fn draw_force_over_compression<DB: DrawingBackend>(
    run: &Run,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    text: bool,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let points = compression_points(run);
    let x_max = points.iter().map(|p| p.0).fold(0.5f64, f64::max) * 1.1;
    let y_max = points.iter().map(|p| p.1).fold(0.1f64, f64::max) * 1.1;
    let label = |n: u32| if text { n } else { 0 };
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(15)
        .x_label_area_size(label(40))
        .y_label_area_size(label(60));
    if text {
        builder.caption(
            "contact force against compression while closing",
            ("sans-serif", 20),
        );
    }
    let mut chart = builder
        .build_cartesian_2d(0.0..x_max, 0.0..y_max)
        .map_err(e)?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc("compression, mm").y_desc("contact_force_n, N");
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw().map_err(e)?;
    chart
        .draw_series(points.iter().map(|&p| Circle::new(p, 4, RED.filled())))
        .map_err(e)?;
    let k = run
        .outcome
        .as_ref()
        .and_then(|o| o.report.as_ref())
        .and_then(|r| r.stiffness);
    let Some(k) = k else {
        return Ok(());
    };
    // The fitted slope through the mean point, N/mm = k / 1000.
    let n = points.len().max(1) as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), p| (a + p.0 / n, b + p.1 / n));
    let slope = k.k_n_per_m / 1000.0;
    let line = chart
        .draw_series(LineSeries::new(
            [0.0, x_max].map(|x| (x, my + slope * (x - mx))),
            BLACK.stroke_width(1),
        ))
        .map_err(e)?;
    if text {
        line.label(format!("measured k {:.1} N/m", k.k_n_per_m))
            .legend(legend_line(BLACK));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}
