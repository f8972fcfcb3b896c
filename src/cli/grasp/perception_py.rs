//! `deligrasp grasp --perception python:MODULE:FUNCTION`: the object's width from a Python
//! perception function, called through an embedded interpreter (cargo feature
//! `embed-python`: `cargo build --release --features embed-python`, which needs Python's
//! development files, e.g. `apt-get install python3-dev`, and numpy in that Python).
//!
//! The function is called as `FUNCTION(description, depth, intrinsics)`: `depth` is an
//! `(H, W)` float64 array in metres (in simulation, the synthetic palm-camera view of the
//! simulated object) and `intrinsics` is `(fx, fy, cx, cy)` in pixels. It returns either
//! the object's points, an `(N, 3)` array in metres, or a mask over `depth`, an `(H, W)`
//! array (non-zero = object). Its width across the closing axis becomes the plan's width.
//! An exception in it is reported with its Python traceback (exit 1).

use crate::Error;
use deligrasp_perception::{GraspOptions, GraspTarget};

/// `MODULE` and `FUNCTION` of `python:MODULE:FUNCTION`.
pub fn parse_spec(spec: &str) -> Result<(String, String), Error> {
    let bad = || Error::Invalid {
        field: "--perception",
        hint: format!(
            "{spec:?}: expected python:MODULE:FUNCTION (e.g. python:my_perception:find_object)"
        ),
    };
    let rest = spec.strip_prefix("python:").ok_or_else(bad)?;
    let (module, function) = rest.rsplit_once(':').ok_or_else(bad)?;
    if module.is_empty() || function.is_empty() {
        return Err(bad());
    }
    Ok((module.to_string(), function.to_string()))
}

fn perception_error(e: deligrasp_perception::PerceptionError) -> Error {
    Error::Invalid {
        field: "--perception",
        hint: format!("the Python function's result: {e}"),
    }
}

/// Runs the Python perception function of `spec` on the simulated view of the described
/// object and returns the grasp target of what it found.
pub fn perceive(
    spec: &str,
    description: &str,
    sim_width_mm: f64,
    options: &GraspOptions,
) -> Result<GraspTarget, Error> {
    let (module, function) = parse_spec(spec)?;
    let scene = deligrasp_perception::SyntheticScene::new(deligrasp_perception::Shape::for_object(
        description,
        sim_width_mm,
    ));
    let view = scene.render().map_err(perception_error)?;
    let points = call(&module, &function, description, &view)?;
    deligrasp_perception::grasp_from_points(&points, options).map_err(perception_error)
}

#[cfg(not(feature = "embed-python"))]
fn call(
    _module: &str,
    _function: &str,
    _description: &str,
    _view: &deligrasp_perception::SyntheticView,
) -> Result<Vec<[f64; 3]>, Error> {
    Err(Error::Invalid {
        field: "--perception",
        hint: "this deligrasp was built without embedded Python; rebuild it with \
               `cargo build --release --features embed-python` (needs python3-dev and numpy)"
            .into(),
    })
}

#[cfg(feature = "embed-python")]
fn call(
    module: &str,
    function: &str,
    description: &str,
    view: &deligrasp_perception::SyntheticView,
) -> Result<Vec<[f64; 3]>, Error> {
    use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
    use pyo3::prelude::*;

    let (h, w) = (view.height, view.width);
    let traceback = |py: Python<'_>, e: PyErr| -> Error {
        let text = py
            .import("traceback")
            .and_then(|tb| {
                tb.call_method1(
                    "format_exception",
                    (e.get_type(py), e.value(py), e.traceback(py)),
                )
            })
            .and_then(|lines| lines.extract::<Vec<String>>())
            .map(|lines| lines.concat())
            .unwrap_or_else(|_| e.to_string());
        Error::Invalid {
            field: "--perception",
            hint: format!("python:{module}:{function} failed:\n{}", text.trim_end()),
        }
    };
    Python::attach(|py| -> Result<Vec<[f64; 3]>, Error> {
        let result = (|| -> PyResult<Py<PyAny>> {
            // The working directory is importable, like `python -m`.
            let sys = py.import("sys")?;
            sys.getattr("path")?.call_method1("insert", (0, "."))?;
            let f = py.import(module)?.getattr(function)?;
            let depth = PyArray1::from_slice(py, &view.depth).reshape([h, w])?;
            let k = view.intrinsics;
            // Its prints go to stderr: stdout is the CLI's (one document with --json).
            let stdout = sys.getattr("stdout")?;
            sys.setattr("stdout", sys.getattr("stderr")?)?;
            let out = f.call1((description, depth, (k.fx, k.fy, k.cx, k.cy)));
            sys.setattr("stdout", stdout)?;
            let out = out?;
            let np = py.import("numpy")?;
            Ok(np
                .call_method1("ascontiguousarray", (out, "float64"))?
                .unbind())
        })()
        .map_err(|e| traceback(py, e))?;
        let array: PyReadonlyArray2<'_, f64> = result.bind(py).extract().map_err(|_| Error::Invalid {
            field: "--perception",
            hint: format!(
                "python:{module}:{function} must return (N, 3) points in metres or an ({h}, {w}) mask"
            ),
        })?;
        let shape = array.shape().to_vec();
        let data = array.as_slice().map_err(|e| Error::Invalid {
            field: "--perception",
            hint: e.to_string(),
        })?;
        if shape == [h, w] {
            let mask: Vec<bool> = data.iter().map(|v| *v != 0.0).collect();
            let image = deligrasp_perception::DepthImage::new(&view.depth, w, h)
                .map_err(perception_error)?;
            deligrasp_perception::points_from_depth(&image, &view.intrinsics, Some(&mask))
                .map_err(perception_error)
        } else if shape.len() == 2 && shape[1] == 3 {
            Ok(data.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
        } else {
            Err(Error::Invalid {
                field: "--perception",
                hint: format!(
                    "python:{module}:{function} returned shape {shape:?}; expected (N, 3) points or an ({h}, {w}) mask"
                ),
            })
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs() {
        assert_eq!(
            parse_spec("python:pkg.mod:find").unwrap(),
            ("pkg.mod".into(), "find".into())
        );
        for bad in ["mod:find", "python:find", "python::find", "python:mod:"] {
            assert!(parse_spec(bad)
                .unwrap_err()
                .to_string()
                .contains("--perception"));
        }
    }
}
