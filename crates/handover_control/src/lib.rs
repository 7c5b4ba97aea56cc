//! Hand-following controller of Melchiorre et al. 2018 with potential-field avoidance, limits and ISO/TS 15066 speed-and-separation monitoring.
#![warn(missing_docs)]
