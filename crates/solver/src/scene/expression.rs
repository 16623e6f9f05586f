//! A body's initial velocity as expressions of the position (`bodies[i].velocity.expression`),
//! parsed and evaluated by the `evalexpr` crate: one expression per component, of `x`, `y`, `z`
//! (m; the axes the scene has) and the constant `pi`. Each is parsed when the scene is
//! checked and evaluated once at the body's centre, so that a syntax error, an unknown
//! variable or a non-numeric or non-finite value is refused with its path before the run.

use evalexpr::{
    build_operator_tree, ContextWithMutableVariables, DefaultNumericTypes, EvalexprError,
    HashMapContext, Node, Value,
};

use super::*;

/// The axis names an expression may use, by axis.
const AXES: [&str; 3] = ["x", "y", "z"];

/// Why a parsed component gave no number.
#[derive(Debug, thiserror::Error)]
enum EvalError {
    /// evalexpr's own (an unknown variable or function, a type error).
    #[error("{0}")]
    Expression(#[from] EvalexprError<DefaultNumericTypes>),
    /// A value of another type (a boolean, a string, a tuple).
    #[error("is {0}, not a number")]
    NotANumber(String),
}

/// Evaluates one parsed component at `x`.
fn eval<const D: usize>(
    node: &Node<DefaultNumericTypes>,
    x: &SVector<f64, D>,
) -> Result<f64, EvalError> {
    let mut ctx = HashMapContext::<DefaultNumericTypes>::new();
    ctx.set_value("pi".into(), Value::Float(std::f64::consts::PI))?;
    for d in 0..D {
        ctx.set_value(AXES[d].into(), Value::Float(x[d]))?;
    }
    match node.eval_with_context(&ctx)? {
        Value::Float(v) => Ok(v),
        Value::Int(i) => Ok(i as f64),
        other => Err(EvalError::NotANumber(format!("{other:?}"))),
    }
}

/// The velocity field of `components` (one per axis), checked at `probe` (the body's centre).
pub(crate) fn velocity_field<const D: usize>(
    path: &str,
    components: &[String],
    probe: &SVector<f64, D>,
) -> Result<VectorFn<D>, SceneError> {
    if components.len() != D {
        return Err(SceneError::new(
            path,
            format!(
                "has {} expressions; the scene's dimension is {D} (one per component)",
                components.len()
            ),
        ));
    }
    let allowed = format!(
        "an expression of {} and pi (evalexpr syntax: + - * / ^, math::sin, math::cos, math::exp, ...)",
        AXES[..D].join(", ")
    );
    let mut nodes = Vec::with_capacity(D);
    for (d, text) in components.iter().enumerate() {
        let node = build_operator_tree::<DefaultNumericTypes>(text).map_err(|e| {
            SceneError::new(
                format!("{path}[{d}]"),
                format!("'{text}': {e}; expected {allowed}"),
            )
        })?;
        match eval(&node, probe) {
            Ok(v) if v.is_finite() => {}
            Ok(v) => {
                return Err(SceneError::new(
                    format!("{path}[{d}]"),
                    format!(
                        "'{text}' is {v} at the body's centre; expected a finite velocity (m/s)"
                    ),
                ))
            }
            Err(e) => {
                return Err(SceneError::new(
                    format!("{path}[{d}]"),
                    format!("'{text}': {e}; expected {allowed}"),
                ))
            }
        }
        nodes.push(node);
    }
    Ok(Arc::new(move |x: &SVector<f64, D>, _t: f64| {
        // Checked at the centre; elsewhere an evaluation error (a domain error of a function)
        // gives NaN.
        SVector::from_fn(|d, _| eval(&nodes[d], x).unwrap_or(f64::NAN))
    }))
}
