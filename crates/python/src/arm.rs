//! A Python object as the arm a grasp lifts with (`grasp(..., arm=obj)`), so a lab with a
//! Franka, an xArm or a LeRobot arm passes its own. The object needs three methods:
//!
//! - `start_move(delta_mm, speed_mm_per_s, accel_m_per_s2)`: start a straight move of the
//!   tool by `delta_mm` (x, y, z in mm, z up) and return once it is under way;
//! - `state()`: return `(position_mm, moving)`, the tool's (x, y, z) in mm and whether it
//!   still moves;
//! - `stop()`: bring the arm to rest.
//!
//! Each call runs on a Python daemon thread of its own and must return within the
//! deadline: an exception (with its traceback) or a call that hangs past it ends the grasp
//! as an arm fault, and the gripper is left safe. A call that never returns keeps its
//! thread, and the interpreter still exits as with any daemon thread.

use std::time::Duration;

use deligrasp_core::arm::{Arm, ArmMove, ArmState};
use deligrasp_core::GripperError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// The thread the calls run on, in Python: a call still hanging when the interpreter
/// exits is left to Python, as any daemon thread is (a thread of ours, or Rust frames on
/// this one, coming back into a finalising interpreter would abort the process).
const WORKER: &std::ffi::CStr = c"
import threading, traceback

def start(arm, calls, answers):
    def serve():
        while True:
            call = calls.get()
            if call is None:
                return
            name, args = call
            try:
                answers.put((True, getattr(arm, name)(*args)))
            except BaseException:
                answers.put((False, traceback.format_exc()))
    threading.Thread(target=serve, name='deligrasp-python-arm', daemon=True).start()
";

/// What the grasp asks of the arm.
enum Call {
    StartMove(ArmMove),
    State,
    Stop,
}

impl Call {
    fn method(&self) -> &'static str {
        match self {
            Self::StartMove(_) => "start_move()",
            Self::State => "state()",
            Self::Stop => "stop()",
        }
    }

    /// The method's name and arguments, for the worker.
    fn to_python<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        match self {
            Self::StartMove(m) => {
                let [x, y, z] = m.delta_mm;
                let args = ((x, y, z), m.speed_mm_per_s, m.accel_m_per_s2).into_pyobject(py)?;
                ("start_move", args).into_pyobject(py)
            }
            Self::State => ("state", PyTuple::empty(py)).into_pyobject(py),
            Self::Stop => ("stop", PyTuple::empty(py)).into_pyobject(py),
        }
    }
}

/// A Python arm behind core's [`Arm`].
pub struct PyArm {
    /// `queue.Queue`s to the worker and back.
    calls: Py<PyAny>,
    answers: Py<PyAny>,
    name: String,
    deadline: Duration,
    /// A call that never returned: the worker is still in it.
    stuck: Option<&'static str>,
}

impl PyArm {
    /// `object` as an arm whose every call must return within `deadline`.
    pub fn new(object: &Bound<'_, PyAny>, deadline: Duration) -> PyResult<Self> {
        for method in ["start_move", "state", "stop"] {
            if !object.hasattr(method)? {
                return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                    "arm: {} has no {method}() method (an arm needs start_move, state and stop)",
                    object.get_type().name()?
                )));
            }
        }
        let py = object.py();
        let name = format!("python:{}", object.get_type().name()?);
        let queue = py.import("queue")?.getattr("Queue")?;
        let (calls, answers) = (queue.call0()?, queue.call0()?);
        let worker = PyModule::from_code(
            py,
            WORKER,
            c"deligrasp_arm_worker.py",
            c"deligrasp_arm_worker",
        )?;
        worker.getattr("start")?.call1((object, &calls, &answers))?;
        Ok(Self {
            calls: calls.unbind(),
            answers: answers.unbind(),
            name,
            deadline,
            stuck: None,
        })
    }

    fn call(&mut self, call: Call) -> Result<Option<ArmState>, GripperError> {
        let method = call.method();
        if let Some(stuck) = self.stuck {
            return Err(self.fault(format!("{stuck} never returned; not calling {method}")));
        }
        let answer = Python::attach(|py| self.ask(py, &call));
        match answer {
            Ok(Some(Ok(state))) => Ok(state),
            Ok(Some(Err(traceback))) => Err(self.fault(format!("{method} raised:\n{traceback}"))),
            Ok(None) => {
                self.stuck = Some(method);
                Err(self.fault(format!(
                    "{method} did not return within {:?}",
                    self.deadline
                )))
            }
            Err(e) => Err(self.fault(format!("{method}: {e}"))),
        }
    }

    /// Hands `call` to the worker and waits for its answer at most the deadline: `None`
    /// when it did not come; the traceback of what the arm raised, or of an answer that
    /// is not what the method returns.
    fn ask(
        &self,
        py: Python<'_>,
        call: &Call,
    ) -> PyResult<Option<Result<Option<ArmState>, String>>> {
        self.calls
            .bind(py)
            .call_method1("put", (call.to_python(py)?,))?;
        let waited = self
            .answers
            .bind(py)
            .call_method1("get", (true, self.deadline.as_secs_f64()));
        let answer = match waited {
            Ok(answer) => answer,
            Err(e) if e.is_instance(py, &py.import("queue")?.getattr("Empty")?) => return Ok(None),
            Err(e) => return Err(e),
        };
        let (returned, value): (bool, Bound<'_, PyAny>) = answer.extract()?;
        if !returned {
            return Ok(Some(Err(value.extract::<String>()?.trim_end().to_string())));
        }
        Ok(Some(match call {
            Call::State => read_state(&value).map(Some).map_err(|e| traceback(py, &e)),
            _ => Ok(None),
        }))
    }

    fn fault(&self, detail: String) -> GripperError {
        GripperError::Arm {
            device: self.name.clone(),
            detail,
        }
    }
}

impl Drop for PyArm {
    /// Ends the worker, unless it is stuck in a call (then it stays, a daemon thread).
    fn drop(&mut self) {
        if self.stuck.is_none() {
            Python::attach(|py| {
                let _ = self.calls.bind(py).call_method1("put", (py.None(),));
            });
        }
    }
}

impl Arm for PyArm {
    fn start_move(&mut self, m: &ArmMove) -> Result<(), GripperError> {
        self.call(Call::StartMove(*m)).map(|_| ())
    }

    fn state(&mut self) -> Result<ArmState, GripperError> {
        let state = self.call(Call::State)?;
        state.ok_or_else(|| self.fault("state() answered nothing".into()))
    }

    fn stop(&mut self) -> Result<(), GripperError> {
        self.call(Call::Stop).map(|_| ())
    }

    fn name(&self) -> String {
        self.name.clone()
    }
}

/// `(position_mm, moving)`, its position three finite numbers.
fn read_state(s: &Bound<'_, PyAny>) -> PyResult<ArmState> {
    let (position_mm, moving): (Vec<f64>, bool) = s.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "state() must return (position_mm, moving): ((x, y, z) in mm, a bool)",
        )
    })?;
    match position_mm[..] {
        [x, y, z] if [x, y, z].iter().all(|v| v.is_finite()) => Ok(ArmState {
            position_mm: [x, y, z],
            moving,
        }),
        _ => Err(pyo3::exceptions::PyValueError::new_err(format!(
            "state(): position_mm must be three finite numbers (x, y, z in mm), got {position_mm:?}"
        ))),
    }
}

/// The exception as Python prints it, traceback first.
fn traceback(py: Python<'_>, e: &PyErr) -> String {
    py.import("traceback")
        .and_then(|tb| {
            tb.call_method1(
                "format_exception",
                (e.get_type(py), e.value(py), e.traceback(py)),
            )
        })
        .and_then(|lines| lines.extract::<Vec<String>>())
        .map(|lines| lines.concat().trim_end().to_string())
        .unwrap_or_else(|_| e.to_string())
}

/// `deligrasp.UrArm(host, config=None)`: a Universal Robots arm (RTDE on 30004, the lift
/// program sent to 30002) as an `arm=` for `grasp()`, within the config's `[arm]` limits.
/// Connecting uploads the lift program and waits until it runs.
#[pyclass(name = "UrArm", module = "deligrasp._native")]
pub struct UrArm {
    inner: std::sync::Mutex<deligrasp_runtime::arm::UrLift>,
    #[pyo3(get)]
    host: String,
}

#[pymethods]
impl UrArm {
    #[new]
    #[pyo3(signature = (host, config=None))]
    fn new(py: Python<'_>, host: &str, config: Option<std::path::PathBuf>) -> PyResult<Self> {
        use deligrasp_runtime::arm::{ArmTarget, UrLift};
        let target = format!("ur:{host}").parse::<ArmTarget>();
        let Ok(ArmTarget::Ur(ip)) = target else {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "host: {host:?} is not an IP address (e.g. 192.168.1.10)"
            )));
        };
        let model = deligrasp_runtime::gripper_model::GripperModel::magpie();
        let (cfg, _) = deligrasp_runtime::config::Config::discover_for(config.as_deref(), &model)
            .map_err(crate::to_py)?;
        let lift = py
            .detach(move || UrLift::connect(ip, &cfg.arm))
            .map_err(|e| crate::to_py(deligrasp_runtime::Error::Gripper(e)))?;
        Ok(Self {
            inner: std::sync::Mutex::new(lift),
            host: host.to_string(),
        })
    }

    /// Starts a straight move of the tool by `delta_mm` (x, y, z, mm).
    fn start_move(
        &self,
        py: Python<'_>,
        delta_mm: Vec<f64>,
        speed_mm_per_s: f64,
        accel_m_per_s2: f64,
    ) -> PyResult<()> {
        let delta_mm: [f64; 3] = delta_mm.try_into().map_err(|d: Vec<f64>| {
            pyo3::exceptions::PyValueError::new_err(format!(
                "delta_mm: expected (x, y, z) in mm, got {} numbers",
                d.len()
            ))
        })?;
        let m = ArmMove {
            delta_mm,
            speed_mm_per_s,
            accel_m_per_s2,
        };
        py.detach(|| self.with(|arm| arm.start_move(&m)))
    }

    /// `(position_mm, moving)`.
    fn state(&self, py: Python<'_>) -> PyResult<((f64, f64, f64), bool)> {
        let s = py.detach(|| self.with(|arm| arm.state()))?;
        Ok((
            (s.position_mm[0], s.position_mm[1], s.position_mm[2]),
            s.moving,
        ))
    }

    /// Brings the arm to rest.
    fn stop(&self, py: Python<'_>) -> PyResult<()> {
        py.detach(|| self.with(|arm| arm.stop()))
    }

    fn __repr__(&self) -> String {
        format!("UrArm(host={:?})", self.host)
    }
}

impl UrArm {
    fn with<T>(
        &self,
        f: impl FnOnce(&mut deligrasp_runtime::arm::UrLift) -> Result<T, GripperError>,
    ) -> PyResult<T> {
        let mut arm = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut arm).map_err(|e| crate::to_py(deligrasp_runtime::Error::Gripper(e)))
    }
}
