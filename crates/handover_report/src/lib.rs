//! Reports: the paper's figures, the 3-D scene and GIF, the offline HTML page and the MCAP replay.
#![warn(missing_docs)]
