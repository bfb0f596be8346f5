//! Why a gradient or an optimiser step cannot be computed, as a diagnostic.

use crate::diag::Diag;
use crate::exec::jit::JitError;
use crate::ir::{BindError, Circuit, NeuronId, ParamId};

/// What went wrong.
#[derive(Debug, thiserror::Error)]
pub enum LearnError {
    /// Only fixed-step methods have a trajectory of known steps to differentiate.
    #[error("gradients need a fixed-step method (euler or rk4), not {0}")]
    Method(String),
    /// The step is not a finite number > 0.
    #[error("the step h = {0} is not a finite number > 0")]
    Step(f64),
    /// A param id that the circuit does not have.
    #[error("the circuit has no param number {0}")]
    NoParam(ParamId),
    /// A neuron id that the circuit does not have.
    #[error("the circuit has no neuron number {0}")]
    NoNeuron(NeuronId),
    /// The same value asked for twice.
    #[error("`{0}` is asked for twice")]
    Duplicate(String),
    /// An initial value the trajectory never reads.
    #[error("the initial value of `{name}` does not reach the trajectory: {why}")]
    InitUnused {
        /// The neuron.
        neuron: NeuronId,
        /// Its name.
        name: String,
        /// Why.
        why: &'static str,
    },
    /// A trained value would change the delay of a neuron that Euler runs as an exact unit delay.
    #[error("training `{param}` changes the delay of `{name}`, which the step h = eps makes an exact unit delay")]
    UnitDelay {
        /// The trained param.
        param: String,
        /// The neuron.
        neuron: NeuronId,
        /// Its name.
        name: String,
    },
    /// The values do not bind.
    #[error(transparent)]
    Bind(#[from] BindError),
    /// The vector of trained values has the wrong length.
    #[error("{got} trained values given, the problem has {expected}")]
    Theta {
        /// Its length.
        got: usize,
        /// The number of trained values.
        expected: usize,
    },
    /// The input rows do not fit the circuit.
    #[error("input rows have {got} values each, the circuit has {expected} input ports")]
    InputWidth {
        /// Values per row.
        got: usize,
        /// Input ports.
        expected: usize,
    },
    /// The circuit has input ports and no input rows were given.
    #[error("the circuit has input ports but no input rows were given")]
    NoInputRows,
    /// A state became NaN or infinite.
    #[error("state `{name}` became {value} at step {step}")]
    NonFinite {
        /// The step that produced it (1 is the first step's result).
        step: usize,
        /// The neuron.
        neuron: NeuronId,
        /// Its name.
        name: String,
        /// The value.
        value: f64,
    },
    /// The record of the trajectory would not fit in memory.
    #[error("a trajectory of {steps} steps needs more memory than this machine can address")]
    TooLong {
        /// Steps asked for.
        steps: usize,
    },
    /// A loss reads another number of values than the problem observes.
    #[error("the loss wrote {got} gradient values, the problem observes {expected} neurons")]
    LossWidth {
        /// Values written.
        got: usize,
        /// Neurons observed.
        expected: usize,
    },
    /// The JIT could not compile a derived program.
    #[error(transparent)]
    Jit(#[from] JitError),
    /// An optimiser's settings or data do not fit.
    #[error("{0}")]
    Optimiser(String),
}

impl LearnError {
    /// The diagnostic, pointing at the declaration involved when there is one.
    pub fn to_diag(&self, circuit: &Circuit) -> Diag {
        if let LearnError::Bind(b) = self {
            return b.to_diag(circuit);
        }
        let help = match self {
            LearnError::Method(_) => "use --method euler or --method rk4 for training",
            LearnError::Step(_) => "give a step such as 0.01",
            LearnError::NoParam(_) | LearnError::NoNeuron(_) => "name a param or neuron of the circuit",
            LearnError::Duplicate(_) => "list each trained value once",
            LearnError::InitUnused { .. } => {
                "train the initial value of a state neuron (eps > 0) or of a dead neuron without an equation"
            }
            LearnError::UnitDelay { .. } => {
                "keep this delay fixed, or run with a step other than the neuron's eps (then it is an ordinary lag)"
            }
            LearnError::Theta { .. } => "give one value per trained param or initial value",
            LearnError::InputWidth { .. } | LearnError::NoInputRows => "give one value per input port in every row",
            LearnError::NonFinite { .. } => "use smaller initial weights, a smaller learning rate or a smaller step",
            LearnError::TooLong { .. } => "use a shorter sequence or truncated BPTT",
            LearnError::LossWidth { .. } => "write one gradient value per observed neuron",
            LearnError::Jit(_) => "run with the interpreter instead (ProgramBackend::Interp)",
            LearnError::Optimiser(_) => "check the optimiser's settings",
            LearnError::Bind(_) => "give every param and initial value a usable value",
        };
        let d = Diag::error("rnnc::learn", self.to_string()).help(help);
        let neuron = match self {
            LearnError::InitUnused { neuron, .. }
            | LearnError::UnitDelay { neuron, .. }
            | LearnError::NonFinite { neuron, .. } => Some(*neuron),
            _ => None,
        };
        match neuron.and_then(|n| circuit.neurons.get(n)) {
            Some(n) => d.label(n.span, "declared here"),
            None => d,
        }
    }
}
