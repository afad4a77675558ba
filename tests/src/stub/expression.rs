//! User expressions (evalexpr), with the usual math functions under their plain names.

use evalexpr::{
    build_operator_tree, ContextWithMutableFunctions, ContextWithMutableVariables, DefaultNumericTypes, EvalexprError,
    Function, HashMapContext, Node, Value,
};

/// A compiled expression over a fixed set of variables.
pub struct Expression {
    source: String,
    tree: Node<DefaultNumericTypes>,
    context: HashMapContext<DefaultNumericTypes>,
    variables: Vec<String>,
}

type MathFunction = fn(f64) -> f64;

/// Functions callable as `sin(x)` besides evalexpr's own (`math::sin`, `min`, `max`, ...).
const PLAIN_FUNCTIONS: [(&str, MathFunction); 14] = [
    ("sin", f64::sin),
    ("cos", f64::cos),
    ("tan", f64::tan),
    ("asin", f64::asin),
    ("acos", f64::acos),
    ("atan", f64::atan),
    ("sinh", f64::sinh),
    ("cosh", f64::cosh),
    ("tanh", f64::tanh),
    ("exp", f64::exp),
    ("ln", f64::ln),
    ("log10", f64::log10),
    ("sqrt", f64::sqrt),
    ("abs", f64::abs),
];

impl Expression {
    /// Parses `source`; every variable it uses must be one of `variables` (or `pi`). The
    /// expression is evaluated once with all variables 0.5 so that unknown functions and type
    /// errors show now, not in the middle of a run.
    pub fn compile(source: &str, variables: &[&str]) -> Result<Self, String> {
        let tree = build_operator_tree::<DefaultNumericTypes>(source).map_err(|e| e.to_string())?;
        if let Some(bad) = tree.iter_variable_identifiers().find(|v| !variables.contains(v) && *v != "pi") {
            return Err(format!("unknown variable '{bad}' (allowed: {}, pi)", variables.join(", ")));
        }
        let mut context = HashMapContext::<DefaultNumericTypes>::new();
        for (name, f) in PLAIN_FUNCTIONS {
            context
                .set_function(
                    name.to_string(),
                    Function::new(move |arg: &Value<DefaultNumericTypes>| Ok(Value::Float(f(arg.as_number()?)))),
                )
                .map_err(|e| e.to_string())?;
        }
        context.set_value("pi".into(), Value::Float(std::f64::consts::PI)).map_err(|e| e.to_string())?;
        let mut expression = Self {
            source: source.to_string(),
            tree,
            context,
            variables: variables.iter().map(|v| v.to_string()).collect(),
        };
        let probe = vec![0.5; variables.len()];
        expression.eval(&probe)?;
        Ok(expression)
    }

    /// Value for the variables in the order given to `compile`. Integer results count as floats.
    pub fn eval(&mut self, values: &[f64]) -> Result<f64, String> {
        for (name, v) in self.variables.iter().zip(values) {
            self.context.set_value(name.clone(), Value::Float(*v)).map_err(|e| e.to_string())?;
        }
        self.tree
            .eval_number_with_context(&self.context)
            .map_err(|e: EvalexprError<DefaultNumericTypes>| format!("'{}': {e}", self.source))
    }

    pub fn source(&self) -> &str {
        &self.source
    }
}
