//! Human input: skeleton recordings (Kinect v2, skeleton-track CSV, Azure Kinect JSON), reaches, time scaling, virtual Kinects and duplex fusion.
#![warn(missing_docs)]
