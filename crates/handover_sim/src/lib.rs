//! The simulator: scenarios, the tick pipeline, the paper's experiment, metrics.
#![warn(missing_docs)]
