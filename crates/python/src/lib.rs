//! # deligrasp-python
//!
//! The extension module `deligrasp._native`: thin pyo3 bindings of the deligrasp runtime
//! (plan, grasp, run logs) and of `deligrasp-perception`. The Python package
//! `python/deligrasp` wraps these functions in typed, documented classes; use that, not
//! this module. Build it with `pip install .` (maturin) from the repository root.
//!
//! Conventions: numpy input is read in place when it is a C-contiguous `float64` array
//! (no copy); long calls release the GIL and check for Ctrl-C; errors become `ValueError`
//! for bad input, `OSError` for files, and the `deligrasp.GripperError` family for
//! hardware, with the CLI's messages. Structured results cross as JSON text, which the
//! Python layer turns into dataclasses.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyKeyboardInterrupt, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use deligrasp_core::controller::NoObserver;
use deligrasp_core::params::EstimateOverrides;
use deligrasp_core::stop::{StopRequest, StopSource};
use deligrasp_core::{Gripper, GripperError as CoreGripperError};
use deligrasp_log::messages::{CommandMessage, PointCloud, SampleMessage};
use deligrasp_perception::ObjectFiles;
use deligrasp_perception::{GraspOptions, PerceptionError};
use deligrasp_runtime::config::Config;
use deligrasp_runtime::gripper_model::GripperModel;
use deligrasp_runtime::job::{self, Backend, GraspDocument, GraspJob, Perceived};
use deligrasp_runtime::pipeline::{self, GraspRequest};
use deligrasp_runtime::runlog::{LogFailure, LogTarget};
use deligrasp_runtime::Error;

pyo3::create_exception!(
    deligrasp,
    GripperError,
    PyException,
    "The gripper failed: no reply, a servo fault, a lost connection, a wrong model. The \
     message is the CLI's, naming the motor or port."
);
pyo3::create_exception!(
    deligrasp,
    GripperTimeoutError,
    GripperError,
    "A motor did not answer in time."
);
pyo3::create_exception!(
    deligrasp,
    ServoFaultError,
    GripperError,
    "A servo reported an error (overload, overheating, voltage, angle limit)."
);
pyo3::create_exception!(
    deligrasp,
    GripperConnectionError,
    GripperError,
    "The serial port could not be opened or was lost."
);
pyo3::create_exception!(
    deligrasp,
    WrongModelError,
    GripperError,
    "A motor answered with an unexpected model number."
);

/// An exception message as the CLI shows text: secrets redacted, control characters
/// escaped ([`deligrasp_core::printable::for_display`]).
fn shown(message: impl AsRef<str>) -> String {
    deligrasp_core::printable::for_display(message.as_ref()).into_owned()
}

/// A JSON document for Python, every string redacted ([`deligrasp_log::json::outgoing`]).
fn outgoing_json<T: serde::Serialize + ?Sized>(value: &T) -> PyResult<String> {
    deligrasp_log::json::outgoing(value)
        .and_then(|doc| serde_json::to_string(&doc))
        .map_err(json_err)
}

fn gripper_err(e: &CoreGripperError, message: String) -> PyErr {
    let message = shown(message);
    match e {
        CoreGripperError::Timeout { .. } => GripperTimeoutError::new_err(message),
        CoreGripperError::Servo { .. } => ServoFaultError::new_err(message),
        CoreGripperError::Connection { .. } => GripperConnectionError::new_err(message),
        CoreGripperError::WrongModel { .. } => WrongModelError::new_err(message),
        CoreGripperError::Interrupted => PyKeyboardInterrupt::new_err(message),
        CoreGripperError::InvalidCommand(_)
        | CoreGripperError::Stopped(_)
        | CoreGripperError::Arm { .. } => GripperError::new_err(message),
    }
}

/// A Python int as an unsigned Rust integer, or a `ValueError` naming the argument (pyo3's
/// own conversion raises an `OverflowError` that names nothing).
fn whole<T: TryFrom<i128>>(value: i128, name: &str) -> PyResult<T> {
    T::try_from(value).map_err(|_| {
        PyValueError::new_err(format!(
            "{name}: expected a whole number from 0 to 2^{} - 1, got {value}",
            std::mem::size_of::<T>() * 8
        ))
    })
}

/// `text` parsed as a setting, the error naming the keyword it came from.
fn parsed<T>(text: &str, name: &str) -> PyResult<T>
where
    T: std::str::FromStr,
    T::Err: std::fmt::Display,
{
    text.parse()
        .map_err(|e: T::Err| PyValueError::new_err(format!("{name}: {e}")))
}

/// `text` parsed as JSON (a shape, a camera's noise), the error naming the keyword it
/// came from.
fn parsed_json<T: serde::de::DeserializeOwned>(text: &str, name: &str) -> PyResult<T> {
    serde_json::from_str(text).map_err(|e| PyValueError::new_err(format!("{name}: {e}")))
}

/// A runtime message in the words of the Python API: the settings it names
/// (`<mass_g>`, see [`deligrasp_core::settings`]) as the keywords they are.
fn python_words(message: &str) -> String {
    deligrasp_core::settings::spell(message, deligrasp_core::settings::as_named)
}

/// The runtime's error as the Python exception with the CLI's message, in the Python
/// API's words.
fn to_py(e: Error) -> PyErr {
    let message = shown(python_words(&e.to_string()));
    match &e {
        Error::Gripper(g) => gripper_err(g, message),
        Error::Unsafe { safe_state, .. } => gripper_err(safe_state, message),
        Error::Io(_) | Error::Calibration { read: Some(_), .. } => PyOSError::new_err(message),
        _ => PyValueError::new_err(message),
    }
}

fn perception_err(e: PerceptionError) -> PyErr {
    PyValueError::new_err(shown(e.to_string()))
}

fn json_err(e: serde_json::Error) -> PyErr {
    PyValueError::new_err(format!("internal JSON: {e}"))
}

/// Points `(N, 3)` float64 as a flat slice, read in place (the caller made it
/// C-contiguous float64; numpy's wrapper did the dtype check).
fn xyz<'a>(points: &'a PyReadonlyArray2<'_, f64>) -> PyResult<&'a [f64]> {
    let shape = points.shape();
    if shape[1] != 3 {
        return Err(PyValueError::new_err(format!(
            "points: expected an (N, 3) array of x, y, z in metres, got shape ({}, {})",
            shape[0], shape[1]
        )));
    }
    points.as_slice().map_err(|_| {
        PyValueError::new_err("points: the array must be C-contiguous (use np.ascontiguousarray)")
    })
}

/// grasp_from_points(points, approach=(0, 0, 1), max_aperture_mm=None, voxel_size_m=None,
/// outlier_neighbors=0, outlier_std_ratio=2.0, closing_depth_m=0.03, remove_strays=True)
/// -> str
///
/// The grasp target of an (N, 3) float64 C-contiguous array of points (metres) as JSON.
/// Reads the array in place and releases the GIL while computing.
#[pyfunction]
#[pyo3(signature = (points, approach=(0.0, 0.0, 1.0), max_aperture_mm=None, voxel_size_m=None, outlier_neighbors=0, outlier_std_ratio=2.0, closing_depth_m=Some(deligrasp_perception::CLOSING_DEPTH_M), remove_strays=true))]
#[allow(clippy::too_many_arguments)]
fn grasp_from_points(
    py: Python<'_>,
    points: PyReadonlyArray2<'_, f64>,
    approach: (f64, f64, f64),
    max_aperture_mm: Option<f64>,
    voxel_size_m: Option<f64>,
    outlier_neighbors: usize,
    outlier_std_ratio: f64,
    closing_depth_m: Option<f64>,
    remove_strays: bool,
) -> PyResult<String> {
    let flat = xyz(&points)?;
    let d = GraspOptions::default();
    let o = GraspOptions {
        approach: [approach.0, approach.1, approach.2],
        max_aperture_mm: max_aperture_mm.unwrap_or(d.max_aperture_mm),
        voxel_size_m,
        outlier_neighbors,
        outlier_std_ratio,
        closing_depth_m,
        remove_strays,
    };
    let target = py
        .detach(|| deligrasp_perception::grasp_from_xyz(flat, &o))
        .map_err(perception_err)?;
    deligrasp_log::json::to_string(&target).map_err(json_err)
}

/// points_from_depth(depth, fx, fy, cx, cy, mask=None) -> ndarray (N, 3)
///
/// Pixels with a depth reading (> 0, metres) selected by the optional boolean mask, as
/// camera-frame points in metres. Reads the arrays in place.
#[pyfunction]
#[pyo3(signature = (depth, fx, fy, cx, cy, mask=None))]
fn points_from_depth<'py>(
    py: Python<'py>,
    depth: PyReadonlyArray2<'py, f64>,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    mask: Option<PyReadonlyArray2<'py, bool>>,
) -> PyResult<Bound<'py, PyAny>> {
    let (h, w) = (depth.shape()[0], depth.shape()[1]);
    let data = depth
        .as_slice()
        .map_err(|_| PyValueError::new_err("depth: the array must be C-contiguous"))?;
    let mask_slice = match &mask {
        Some(m) => {
            let s = m.shape();
            if (s[0], s[1]) != (h, w) {
                return Err(PyValueError::new_err(format!(
                    "mask: expected shape ({h}, {w}) like depth, got ({}, {})",
                    s[0], s[1]
                )));
            }
            Some(
                m.as_slice()
                    .map_err(|_| PyValueError::new_err("mask: the array must be C-contiguous"))?,
            )
        }
        None => None,
    };
    let k = deligrasp_perception::Intrinsics::new(fx, fy, cx, cy);
    let points = py
        .detach(|| {
            let image = deligrasp_perception::DepthImage::new(data, w, h)?;
            deligrasp_perception::points_from_depth(&image, &k, mask_slice)
        })
        .map_err(perception_err)?;
    let n = points.len();
    let flat: Vec<f64> = points.into_iter().flatten().collect();
    Ok(PyArray1::from_vec(py, flat).reshape([n, 3])?.into_any())
}

/// A rendered depth view: (depth image, mask, intrinsics fx, fy, cx, cy).
type RenderedView<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, (f64, f64, f64, f64));

/// synthetic_view(shape_json, yaw_rad=0.0, offset_m=(0, 0), camera_height_m=0.25,
/// width=640, height=480, fx=600, fy=600, cx=None, cy=None, noise_json=None)
/// -> (depth, mask, intrinsics)
///
/// A ray-cast depth image (metres) of one of the simulator's shapes on a table seen
/// from straight above, with the object's mask, and a depth camera's noise when
/// `noise_json` (a `CameraNoise`) is given.
#[pyfunction]
#[pyo3(signature = (shape_json, yaw_rad=0.0, offset_m=(0.0, 0.0), camera_height_m=0.25, width=640, height=480, fx=600.0, fy=600.0, cx=None, cy=None, noise_json=None))]
#[allow(clippy::too_many_arguments)]
fn synthetic_view<'py>(
    py: Python<'py>,
    shape_json: &str,
    yaw_rad: f64,
    offset_m: (f64, f64),
    camera_height_m: f64,
    width: usize,
    height: usize,
    fx: f64,
    fy: f64,
    cx: Option<f64>,
    cy: Option<f64>,
    noise_json: Option<&str>,
) -> PyResult<RenderedView<'py>> {
    let shape: deligrasp_perception::Shape = parsed_json(shape_json, "shape")?;
    let noise: deligrasp_perception::CameraNoise = match noise_json {
        Some(text) => parsed_json(text, "noise")?,
        None => deligrasp_perception::CameraNoise::NONE,
    };
    let k = deligrasp_perception::Intrinsics::new(
        fx,
        fy,
        cx.unwrap_or((width as f64 - 1.0) / 2.0),
        cy.unwrap_or((height as f64 - 1.0) / 2.0),
    );
    let scene = deligrasp_perception::SyntheticScene {
        shape,
        yaw_rad,
        offset_m: [offset_m.0, offset_m.1],
        camera_height_m,
        intrinsics: k,
        width,
        height,
    };
    let view = py
        .detach(|| {
            let mut view = scene.render()?;
            noise.apply(&mut view)?;
            Ok(view)
        })
        .map_err(perception_err)?;
    let depth = PyArray1::from_vec(py, view.depth).reshape([height, width])?;
    let mask = PyArray1::from_vec(py, view.mask).reshape([height, width])?;
    Ok((depth.into_any(), mask.into_any(), (k.fx, k.fy, k.cx, k.cy)))
}

/// plan(description, verb="pick", width_mm=None, response_text=None, variant=None,
/// format=None, config=None, llm_base_url=None, model=None, samples=None,
/// no_cache=False, refresh=False, api_key_env=None, temperature=None, json_mode=None,
/// max_tokens=None, llm_timeout_s=None) -> str
///
/// Plans like `deligrasp plan --json` and returns the same flat JSON object. The LLM
/// keywords are `plan`'s flags of the same names and win over the config's `[planner]`.
#[pyfunction]
#[pyo3(signature = (description, verb="pick", width_mm=None, response_text=None, variant=None, format=None, config=None, llm_base_url=None, model=None, samples=None, no_cache=false, refresh=false, api_key_env=None, temperature=None, json_mode=None, max_tokens=None, llm_timeout_s=None))]
#[allow(clippy::too_many_arguments)]
fn plan(
    py: Python<'_>,
    description: &str,
    verb: &str,
    width_mm: Option<f64>,
    response_text: Option<String>,
    variant: Option<&str>,
    format: Option<&str>,
    config: Option<PathBuf>,
    llm_base_url: Option<String>,
    model: Option<String>,
    samples: Option<i128>,
    no_cache: bool,
    refresh: bool,
    api_key_env: Option<String>,
    temperature: Option<f64>,
    json_mode: Option<&str>,
    max_tokens: Option<i128>,
    llm_timeout_s: Option<f64>,
) -> PyResult<String> {
    use deligrasp_planner::CachePolicy;
    use deligrasp_runtime::llm_settings::{AnswerSettings, LlmSettings};
    let (mut cfg, _) = Config::discover(config.as_deref()).map_err(to_py)?;
    let llm = LlmSettings {
        llm_base_url,
        model,
        api_key_env,
        temperature,
        json_mode: json_mode.map(|m| parsed(m, "json_mode")).transpose()?,
        max_tokens: max_tokens.map(|n| whole(n, "max_tokens")).transpose()?,
        llm_timeout_s,
    };
    let answer = AnswerSettings {
        format: format.map(|f| parsed(f, "format")).transpose()?,
        samples: samples.map(|n| whole(n, "samples")).transpose()?,
    };
    let p = &mut cfg.planner;
    if let Some(v) = variant {
        p.variant = parsed(v, "variant")?;
    }
    let invalid = |e: Error| PyValueError::new_err(shown(e.to_string()));
    llm.apply(p).map_err(invalid)?;
    answer.apply(p).map_err(invalid)?;
    // The same checks as `deligrasp plan` and `grasp`, before anything is asked.
    let request = GraspRequest {
        verb: verb.to_string(),
        width_mm,
        ..GraspRequest::new(description)
    };
    let query = deligrasp_runtime::planning::query_for(&request, &cfg)
        .map_err(|e| to_py(Error::Input(e)))?;
    let cfg_ref = &cfg;
    let result = py.detach(move || -> Result<serde_json::Value, String> {
        let answer = match response_text {
            Some(text) => {
                let apertures = deligrasp_planner::apertures(&cfg_ref.gripper);
                let plan =
                    deligrasp_planner::parse_reply(&text, query.variant, query.format, &apertures)
                        .map_err(|e| format!("response_text: the answer could not be used: {e}"))?;
                deligrasp_planner::Answer::from_saved_reply(plan, text)
            }
            None => {
                let policy = CachePolicy {
                    no_cache,
                    refresh,
                    offline: false,
                };
                deligrasp_runtime::planning::plan_query(&query, cfg_ref, policy)
                    .map_err(|e| e.to_string())?
            }
        };
        let plan = deligrasp_runtime::planning::derive_answer(query.variant, &answer, cfg_ref)
            .map_err(|e| e.to_string())?;
        deligrasp_runtime::planning::plan_json(&plan, &answer, &query.description, &query.verb)
            .map_err(|e| format!("internal JSON: {e}"))
    });
    let mut doc = result.map_err(|e| PyValueError::new_err(shown(python_words(&e))))?;
    deligrasp_runtime::planning::spell_warnings(&mut doc, python_words);
    outgoing_json(&doc)
}

/// A simulated MAGPIE holding one catalog object (see `deligrasp objects`).
#[pyclass(module = "deligrasp._native", frozen)]
struct SimGripper {
    #[pyo3(get)]
    object: Option<String>,
    #[pyo3(get)]
    seed: u64,
    #[pyo3(get)]
    realtime: bool,
}

#[pymethods]
impl SimGripper {
    #[new]
    #[pyo3(signature = (object=None, seed=0, realtime=false))]
    fn new(object: Option<String>, seed: i128, realtime: bool) -> PyResult<Self> {
        let seed = whole(seed, "seed")?;
        if let Some(o) = &object {
            if deligrasp_core::catalog::find(o).is_none() {
                let known: Vec<String> = deligrasp_core::catalog::all()
                    .iter()
                    .map(|c| c.description().to_string())
                    .collect();
                return Err(PyValueError::new_err(format!(
                    "object: {o:?} is not in the catalog ({})",
                    known.join(", ")
                )));
            }
        }
        Ok(Self {
            object,
            seed,
            realtime,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "SimGripper(object={:?}, seed={}, realtime={})",
            self.object, self.seed, self.realtime
        )
    }
}

type SerialMagpie = deligrasp_core::magpie::Magpie<Box<dyn serialport::SerialPort>>;

/// The real MAGPIE gripper on a serial port, opened and started at construction.
#[pyclass(module = "deligrasp._native", frozen)]
struct Magpie {
    /// `None` once closed.
    inner: Mutex<Option<SerialMagpie>>,
    #[pyo3(get)]
    port: String,
    #[pyo3(get)]
    warnings: Vec<String>,
    /// Its calibration, whose limits every grasp's config may narrow, not widen.
    model: GripperModel,
}

#[pymethods]
impl Magpie {
    #[new]
    #[pyo3(signature = (port, calibration=None, baud=None, config=None))]
    fn new(
        py: Python<'_>,
        port: String,
        calibration: Option<PathBuf>,
        baud: Option<u32>,
        config: Option<PathBuf>,
    ) -> PyResult<Self> {
        // As the CLI: the calibration and the config's limits are checked before the
        // port is opened.
        let model = GripperModel::load(calibration.as_deref())
            .and_then(|m| m.with_baud(baud))
            .map_err(to_py)?;
        let (cfg, _) = Config::discover_for(config.as_deref(), &model).map_err(to_py)?;
        let (cal, limits) = (model.calibration.clone(), cfg.gripper);
        let p = port.clone();
        let magpie = py
            .detach(move || SerialMagpie::open(&p, cal, limits))
            .map_err(|e| to_py(Error::Gripper(e)))?;
        let warnings = magpie.warnings().to_vec();
        Ok(Self {
            inner: Mutex::new(Some(magpie)),
            port,
            warnings,
            model,
        })
    }

    /// Leaves the gripper safe and closes the port.
    fn close(&self, py: Python<'_>) -> PyResult<()> {
        // A lock poisoned by a panic elsewhere still holds the gripper to make safe.
        let taken = self.inner.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some(mut m) = taken {
            py.detach(move || m.make_safe())
                .map_err(|e| to_py(Error::Gripper(e)))?;
        }
        Ok(())
    }

    fn __repr__(&self) -> String {
        format!("Magpie(port={:?})", self.port)
    }
}

/// A `Magpie` the script let go of without `close()` (or at interpreter exit) still
/// leaves the gripper as its `on_fault` says: a grasp from Python holds on success, for the
/// script to lift, so nobody else would release it.
impl Drop for Magpie {
    fn drop(&mut self) {
        let taken = self
            .inner
            .get_mut()
            .unwrap_or_else(|p| p.into_inner())
            .take();
        if let Some(mut m) = taken {
            // Nothing to report to: the object is going away.
            let _ = m.make_safe();
        }
    }
}

/// The stops a grasp from Python watches: the run's [`StopRequest`] (a log that can no
/// longer be written) and, every 20 ms of wall time, the interpreter's pending signals
/// (Ctrl-C), whose exception is kept to be raised once the gripper is safe.
struct PythonStops {
    stop: StopRequest,
    last: Instant,
    error: Option<PyErr>,
}

impl PythonStops {
    fn new(stop: StopRequest) -> Self {
        Self {
            stop,
            last: Instant::now(),
            error: None,
        }
    }
}

impl StopSource for PythonStops {
    fn arm(&self) {
        self.stop.arm();
    }

    fn made_safe(&self) {
        self.stop.made_safe();
    }

    fn check(&mut self) -> Result<(), CoreGripperError> {
        self.stop.check()?;
        if self.error.is_some() {
            return Err(CoreGripperError::Interrupted);
        }
        if self.last.elapsed() >= Duration::from_millis(20) {
            self.last = Instant::now();
            if let Err(e) = Python::attach(|py| py.check_signals()) {
                self.error = Some(e);
                return Err(CoreGripperError::Interrupted);
            }
        }
        Ok(())
    }
}

/// grasp(description, verb="pick", gripper=None, points=None, width_mm=None,
/// log_dir=None, log=True, seed=None, config=None, hold_s=None, approach=(0, 0, 1),
/// strategy="dg", mass_g=None, friction_coefficient=None, k_n_per_m=None,
/// dx_mm=None, arm=None, arm_timeout_s=1.0, points_file=None, depth=None,
/// intrinsics=None, mask=None) -> str
///
/// Perceives (points, a point-cloud file `points_file` (.ply/.pcd/.npy), a depth PNG
/// `depth` with its `intrinsics` TOML and optional `mask` PNG, read as the CLI's
/// `--points`/`--depth` read them, else the synthetic view of a simulated object), plans and runs one
/// grasp like `deligrasp grasp --json`, writing the run log; returns the JSON document.
/// `arm`: any object with `start_move(delta_mm, speed_mm_per_s, accel_m_per_s2)`,
/// `state() -> (position_mm, moving)` and `stop()`, which lifts a `Magpie` gripper by
/// `[controller.lift]` within `[arm]`, then sets the object down (each call must return
/// within `arm_timeout_s`).
#[pyfunction]
#[pyo3(signature = (description, verb="pick", gripper=None, points=None, width_mm=None, log_dir=None, log=true, seed=None, config=None, hold_s=None, approach=(0.0, 0.0, 1.0), strategy="dg", mass_g=None, friction_coefficient=None, k_n_per_m=None, dx_mm=None, arm=None, arm_timeout_s=1.0, points_file=None, depth=None, intrinsics=None, mask=None))]
#[allow(clippy::too_many_arguments)]
fn grasp(
    py: Python<'_>,
    description: &str,
    verb: &str,
    gripper: Option<&Bound<'_, PyAny>>,
    points: Option<PyReadonlyArray2<'_, f64>>,
    width_mm: Option<f64>,
    log_dir: Option<PathBuf>,
    log: bool,
    seed: Option<i128>,
    config: Option<PathBuf>,
    hold_s: Option<f64>,
    approach: (f64, f64, f64),
    strategy: &str,
    mass_g: Option<f64>,
    friction_coefficient: Option<f64>,
    k_n_per_m: Option<f64>,
    dx_mm: Option<f64>,
    arm: Option<&Bound<'_, PyAny>>,
    arm_timeout_s: f64,
    points_file: Option<PathBuf>,
    depth: Option<PathBuf>,
    intrinsics: Option<PathBuf>,
    mask: Option<PathBuf>,
) -> PyResult<String> {
    let files = object_files(points.is_some(), points_file, depth, intrinsics, mask)?;
    let strategy: deligrasp_runtime::strategy::Strategy = parsed(strategy, "strategy")?;
    let (sim, magpie) = gripper_kind(gripper)?;
    let mut arm = python_arm(arm, arm_timeout_s, magpie.is_some())?;
    let seed: Option<u64> = seed.map(|s| whole(s, "seed")).transpose()?;
    let (cfg, config_file) = grasp_config(config.as_deref(), hold_s, sim, magpie)?;
    let seed = seed.or(sim.map(|s| s.seed)).unwrap_or(0);
    let flat = match &points {
        Some(p) => Some(xyz(p)?),
        None => None,
    };
    let o = job::grasp_options(
        [approach.0, approach.1, approach.2],
        cfg.gripper.max_aperture_mm,
    );
    let mut magpie_guard = match magpie {
        Some(m) => {
            let guard = m.get().inner.lock().map_err(|_| {
                GripperError::new_err("gripper: the Magpie is in use by another thread")
            })?;
            Some(guard)
        }
        None => None,
    };
    let magpie_slot: Option<&mut Option<SerialMagpie>> = magpie_guard.as_deref_mut();
    let call = GraspCall {
        request: GraspRequest {
            description: description.to_string(),
            verb: verb.to_string(),
            width_mm,
            width_uncertainty_mm: None,
            object: sim.and_then(|s| s.object.clone()),
            overrides: EstimateOverrides {
                mass_g,
                friction_coefficient,
                k_n_per_m,
                dx_mm,
            },
            strategy,
        },
        config: cfg,
        config_file,
        log: log_target(log_dir, log),
        seed,
    };
    let seen = Seen {
        points: flat,
        files,
    };
    let result = py.detach(move || run_grasp(call, seen, &o, magpie_slot, arm.as_mut()));
    let (doc, interrupted, warnings) = result.map_err(to_py)?;
    // What planning and the run noticed, as Python warnings (shown as every message is).
    let warn = py.import("warnings")?;
    for w in &warnings {
        warn.call_method1("warn", (shown(python_words(w)),))?;
    }
    match interrupted {
        Some(e) => Err(e),
        None => outgoing_json(&doc),
    }
}

/// The files `grasp()` perceives from, if any: a point cloud, or a depth image with its
/// intrinsics (and mask); points given twice, or a depth image without its intrinsics,
/// are refused.
fn object_files(
    has_array: bool,
    points_file: Option<PathBuf>,
    depth: Option<PathBuf>,
    intrinsics: Option<PathBuf>,
    mask: Option<PathBuf>,
) -> PyResult<Option<ObjectFiles>> {
    let refuse = |m: &str| Err(PyValueError::new_err(m.to_string()));
    let Some(depth) = depth else {
        if mask.is_some() {
            return refuse("mask: goes with depth (a mask of its pixels)");
        }
        if intrinsics.is_some() {
            return refuse("intrinsics: goes with depth (the depth image's camera)");
        }
        return Ok(points_file.map(ObjectFiles::Points));
    };
    if has_array || points_file.is_some() {
        return refuse("points, depth: give the object's points or a depth image, not both");
    }
    let Some(intrinsics) = intrinsics else {
        return refuse("depth: needs intrinsics, the camera's TOML file");
    };
    Ok(Some(ObjectFiles::Depth {
        depth,
        intrinsics,
        mask,
    }))
}

/// The arm `grasp()` was given, if any: only a Magpie is lifted by one (the simulated
/// gripper hangs from a simulated arm of its own).
fn python_arm(
    arm: Option<&Bound<'_, PyAny>>,
    timeout_s: f64,
    on_magpie: bool,
) -> PyResult<Option<arm::PyArm>> {
    let Some(arm) = arm else {
        return Ok(None);
    };
    if !on_magpie {
        return Err(PyValueError::new_err(
            "arm: the simulated gripper hangs from a simulated arm of its own; an arm lifts a deligrasp.Magpie",
        ));
    }
    if !(timeout_s.is_finite() && timeout_s > 0.0 && timeout_s <= 60.0) {
        return Err(PyValueError::new_err(format!(
            "arm_timeout_s: expected a number in (0, 60] s, got {timeout_s}"
        )));
    }
    arm::PyArm::new(arm, Duration::from_secs_f64(timeout_s)).map(Some)
}

/// The simulated gripper or the Magpie that `grasp()` was given (neither: the
/// simulator with its defaults); anything else is refused.
#[allow(clippy::type_complexity)]
fn gripper_kind<'a, 'py>(
    gripper: Option<&'a Bound<'py, PyAny>>,
) -> PyResult<(Option<&'a SimGripper>, Option<&'a Bound<'py, Magpie>>)> {
    let sim = match gripper {
        None => None,
        Some(g) => match g.cast::<SimGripper>() {
            Ok(s) => Some(s.get()),
            Err(_) => None,
        },
    };
    let magpie = match gripper {
        Some(g) if sim.is_none() => Some(g.cast::<Magpie>().map_err(|_| {
            PyValueError::new_err("gripper: expected deligrasp.SimGripper or deligrasp.Magpie")
        })?),
        _ => None,
    };
    Ok((sim, magpie))
}

/// The configuration a `grasp()` runs with: the file's (or the defaults) within the
/// gripper's limits, with the call's hold time and the simulated gripper's realtime.
fn grasp_config(
    config: Option<&std::path::Path>,
    hold_s: Option<f64>,
    sim: Option<&SimGripper>,
    magpie: Option<&Bound<'_, Magpie>>,
) -> PyResult<(Config, Option<PathBuf>)> {
    // A real gripper's limits are its calibration's; a simulated one's the MAGPIE's.
    let model = magpie.map_or_else(GripperModel::magpie, |m| m.get().model.clone());
    let (mut cfg, config_file) = Config::discover_for(config, &model).map_err(to_py)?;
    if let Some(h) = hold_s {
        cfg.controller.hold_s = h;
    }
    // As the CLI's --realtime: on when asked for, else the config file's `[sim] realtime`.
    cfg.sim.realtime |= sim.is_some_and(|s| s.realtime);
    Ok((cfg, config_file))
}

/// Where `grasp()` writes its run log: `log_dir`, else the CLI's default, unless
/// `log=False`.
fn log_target(log_dir: Option<PathBuf>, log: bool) -> LogTarget {
    match (log_dir, log) {
        (_, false) => LogTarget::Off,
        (Some(d), true) => LogTarget::Dir(d),
        (None, true) => LogTarget::Dir(deligrasp_runtime::runlog::DEFAULT_LOG_DIR.into()),
    }
}

/// A `grasp()` call read from its Python arguments.
struct GraspCall {
    /// The request, its width as given (points may set it).
    request: GraspRequest,
    config: Config,
    config_file: Option<PathBuf>,
    log: LogTarget,
    seed: u64,
}

/// What `grasp()` was given to perceive from: points, or files (at most one of them).
struct Seen<'a> {
    /// `(N, 3)` points, metres, flat.
    points: Option<&'a [f64]>,
    /// A point cloud or a depth frame, read without the GIL.
    files: Option<ObjectFiles>,
}

/// What a grasp returns to Python: the document (or the interruption that ended it)
/// and the warnings to raise.
type GraspReturn = (serde_json::Value, Option<PyErr>, Vec<String>);

/// Perceives (the given points, else, in simulation without a width, the simulated
/// camera's view, as the CLI does), plans and runs the grasp through the one pipeline;
/// runs without the GIL.
fn run_grasp(
    mut call: GraspCall,
    seen: Seen<'_>,
    options: &GraspOptions,
    magpie: Option<&mut Option<SerialMagpie>>,
    arm: Option<&mut arm::PyArm>,
) -> Result<GraspReturn, Error> {
    let given = seen.points.is_some() || seen.files.is_some();
    let perceived = match (seen.points, &seen.files) {
        (Some(xyz), _) => Some(Perceived::from_points(xyz.to_vec(), options)?),
        (None, Some(files)) => Some(Perceived::from_files(files, options)?),
        _ if magpie.is_none() && call.request.width_mm.is_none() => {
            let r = &call.request;
            Perceived::simulated_view(r.object.as_deref().unwrap_or(&r.description), options)?
        }
        _ => None,
    };
    // Points the caller gave (or files of them) set the width; the simulated camera's
    // view is recorded and reported, but the catalog's measured width plans the grasp (a
    // single view reads curved objects up to ~1.5 mm narrow).
    if given && call.request.width_mm.is_none() {
        // A perceived width opens the fingers by its uncertainty; a given one is exact.
        call.request.width_mm = perceived.as_ref().map(|p| p.target.width_mm);
        call.request.width_uncertainty_mm =
            perceived.as_ref().map(|p| p.target.width_uncertainty_mm);
    }
    let planned = pipeline::plan(&call.request, &call.config)?;
    // A log that can no longer be written stops the grasp, as in the CLI.
    let stop = StopRequest::new();
    let grasp_job = GraspJob {
        request: &call.request,
        planned: &planned,
        config: &call.config,
        config_file: call.config_file.as_deref(),
        log: &call.log,
        log_failure: LogFailure::Stop,
        perceived: perceived.as_ref(),
        stop: &stop,
        arm: None,
        mirror: None,
    };
    let backend = match magpie {
        None => Backend::Sim { seed: call.seed },
        Some(Some(m)) => match arm {
            Some(arm) => Backend::MagpieOnArm(m, arm),
            None => Backend::Magpie(m),
        },
        Some(None) => {
            return Err(Error::Gripper(CoreGripperError::Connection {
                device: "Magpie".into(),
                detail: "closed; create a new deligrasp.Magpie".into(),
            }))
        }
    };
    let name = (backend.name(), backend.seed());
    let notes = std::sync::Mutex::new(planned.warnings.clone());
    let warn = |w: String| notes.lock().unwrap_or_else(|p| p.into_inner()).push(w);
    let mut stops = PythonStops::new(stop.clone());
    let ended = job::execute(&grasp_job, backend, &mut stops, &mut NoObserver, &warn)?;
    let warnings = notes.into_inner().unwrap_or_else(|p| p.into_inner());
    if let Some(e) = stops.error.take() {
        return Ok((serde_json::Value::Null, Some(e), warnings));
    }
    let report = ended.result?;
    let doc = GraspDocument::new(&grasp_job, name, &report, ended.left, &ended.log)
        .to_json()
        .map_err(std::io::Error::other)?;
    Ok((doc, None, warnings))
}

/// read_log(path) -> dict
///
/// A run log read into a dict: JSON text of `plan`, `outcome`, `metadata`, `steps`;
/// numpy arrays of the samples and commands; `truncated` and `warnings`.
#[pyfunction]
fn read_log<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let p = path.clone();
    let run = py
        .detach(move || deligrasp_log::Run::read_file(&p))
        .map_err(|e| match e {
            deligrasp_log::LogError::Io { .. } => PyOSError::new_err(shown(e.to_string())),
            _ => PyValueError::new_err(shown(e.to_string())),
        })?;
    let out = PyDict::new(py);
    let to_json = |v: &dyn erased::Ser| v.json();
    out.set_item("path", path.display().to_string())?;
    out.set_item("plan", to_json(&run.plan).map_err(json_err)?)?;
    out.set_item("outcome", to_json(&run.outcome).map_err(json_err)?)?;
    out.set_item(
        "metadata",
        to_json(&run.metadata_records).map_err(json_err)?,
    )?;
    out.set_item("steps", to_json(&run.steps).map_err(json_err)?)?;
    out.set_item("truncated", run.truncated)?;
    out.set_item("warnings", run.warnings.clone())?;
    out.set_item("samples", samples_dict(py, &run.samples)?)?;
    out.set_item("commands", commands_dict(py, &run.commands)?)?;
    out.set_item("point_clouds", point_clouds(py, &run.point_clouds)?)?;
    out.set_item("grasp_poses", to_json(&run.grasp_poses).map_err(json_err)?)?;
    out.set_item("tool_poses", to_json(&run.tool_poses).map_err(json_err)?)?;
    out.set_item("arm", to_json(&run.arm).map_err(json_err)?)?;
    Ok(out)
}

/// A phase's name as the logs spell it (`"close"`).
fn phase_name(p: &deligrasp_core::controller::Phase) -> String {
    serde_json::to_value(p)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// `read_log`'s samples: one numpy array a field (`t` and `t_s` the same), the finger
/// forces as an `(N, 2)` array, and the phases as a list of names.
fn samples_dict<'py>(py: Python<'py>, s: &[SampleMessage]) -> PyResult<Bound<'py, PyDict>> {
    let samples = PyDict::new(py);
    let t = PyArray1::from_vec(py, s.iter().map(|x| x.t_s).collect());
    samples.set_item("t", &t)?;
    samples.set_item("t_s", &t)?;
    samples.set_item(
        "aperture_mm",
        PyArray1::from_vec(py, s.iter().map(|x| x.aperture_mm).collect()),
    )?;
    samples.set_item(
        "contact_force_n",
        PyArray1::from_vec(py, s.iter().map(|x| x.contact_force_n).collect()),
    )?;
    samples.set_item(
        "force_limit_n",
        PyArray1::from_vec(py, s.iter().map(|x| x.force_limit_n).collect()),
    )?;
    samples.set_item(
        "finger_force_n",
        PyArray1::from_vec(py, s.iter().flat_map(|x| x.finger_force_n).collect())
            .reshape([s.len(), 2])?,
    )?;
    samples.set_item(
        "moving",
        PyArray1::from_vec(py, s.iter().map(|x| x.moving).collect()),
    )?;
    samples.set_item(
        "phase",
        s.iter().map(|x| phase_name(&x.phase)).collect::<Vec<_>>(),
    )?;
    Ok(samples)
}

/// `read_log`'s commands: one numpy array a field, and the phases as a list of names.
fn commands_dict<'py>(py: Python<'py>, c: &[CommandMessage]) -> PyResult<Bound<'py, PyDict>> {
    let commands = PyDict::new(py);
    commands.set_item(
        "t",
        PyArray1::from_vec(py, c.iter().map(|x| x.t_s).collect()),
    )?;
    commands.set_item(
        "aperture_mm",
        PyArray1::from_vec(py, c.iter().map(|x| x.aperture_mm).collect()),
    )?;
    commands.set_item(
        "force_limit_n",
        PyArray1::from_vec(py, c.iter().map(|x| x.force_limit_n).collect()),
    )?;
    commands.set_item(
        "phase",
        c.iter().map(|x| phase_name(&x.phase)).collect::<Vec<_>>(),
    )?;
    Ok(commands)
}

/// `read_log`'s point clouds that carry x, y, z, each as an `(N, 3)` numpy array.
fn point_clouds<'py>(py: Python<'py>, clouds: &[PointCloud]) -> PyResult<Vec<Bound<'py, PyAny>>> {
    clouds
        .iter()
        .filter_map(|pc| pc.xyz())
        .map(|pts| {
            let n = pts.len();
            let flat: Vec<f64> = pts.into_iter().flatten().map(f64::from).collect();
            PyArray1::from_vec(py, flat)
                .reshape([n, 3])
                .map(|a| a.into_any())
        })
        .collect()
}

mod arm;

mod erased {
    /// Anything serialisable, as JSON text with non-finite numbers spelled as in the logs
    /// (keeps `read_log` short).
    pub trait Ser {
        fn json(&self) -> Result<String, serde_json::Error>;
    }
    impl<T: serde::Serialize> Ser for T {
        fn json(&self) -> Result<String, serde_json::Error> {
            deligrasp_log::json::to_string(self)
        }
    }
}

/// shape_width_mm(shape_json, closing_depth_m=None) -> float
///
/// The true width of a simulated shape a top-down grasp meets with its fingertips
/// `closing_depth_m` below the top (the whole object's when None), mm.
#[pyfunction]
#[pyo3(signature = (shape_json, closing_depth_m=None))]
fn shape_width_mm(shape_json: &str, closing_depth_m: Option<f64>) -> PyResult<f64> {
    let shape: deligrasp_perception::Shape = parsed_json(shape_json, "shape")?;
    Ok(match closing_depth_m {
        Some(d) => shape.width_at_mm(d),
        None => shape.width_mm(),
    })
}

/// perceive_simulated(description, width_mm) -> str
///
/// The grasp target (JSON) a palm camera would see for a simulated object.
#[pyfunction]
fn perceive_simulated(py: Python<'_>, description: &str, width_mm: f64) -> PyResult<String> {
    let d = description.to_string();
    let t = py
        .detach(move || {
            deligrasp_perception::perceive_simulated(&d, width_mm, &GraspOptions::default())
        })
        .map_err(perception_err)?;
    deligrasp_log::json::to_string(&t).map_err(json_err)
}

/// The catalog as JSON: name, aliases, width_mm of each object.
#[pyfunction]
fn catalog() -> PyResult<String> {
    let v = deligrasp_core::catalog::all()
        .iter()
        .map(|o| {
            deligrasp_log::json_object! {
                "id": o.id, "name": o.name, "aliases": o.aliases, "width_mm": o.width_mm,
            }
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(json_err)?;
    deligrasp_log::json::to_string(&v).map_err(json_err)
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(grasp_from_points, m)?)?;
    m.add_function(wrap_pyfunction!(points_from_depth, m)?)?;
    m.add_function(wrap_pyfunction!(synthetic_view, m)?)?;
    m.add_function(wrap_pyfunction!(perceive_simulated, m)?)?;
    m.add_function(wrap_pyfunction!(shape_width_mm, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(grasp, m)?)?;
    m.add_function(wrap_pyfunction!(read_log, m)?)?;
    m.add_function(wrap_pyfunction!(catalog, m)?)?;
    m.add_class::<SimGripper>()?;
    m.add_class::<Magpie>()?;
    m.add_class::<arm::UrArm>()?;
    m.add("GripperError", py.get_type::<GripperError>())?;
    m.add("GripperTimeoutError", py.get_type::<GripperTimeoutError>())?;
    m.add("ServoFaultError", py.get_type::<ServoFaultError>())?;
    m.add(
        "GripperConnectionError",
        py.get_type::<GripperConnectionError>(),
    )?;
    m.add("WrongModelError", py.get_type::<WrongModelError>())?;
    Ok(())
}
