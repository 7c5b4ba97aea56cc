//! Point clouds and their PLY input/output.
//!
//! Reading accepts PLY 1.0 in `ascii` or `binary_little_endian` encoding with a `vertex`
//! element whose `x`, `y`, `z` properties are `float` or `double` (other properties and other
//! elements are read and ignored), through the `ply-rs-bw` crate (a maintained fork of
//! `ply-rs`). Everything else is refused with [`CalibError::Ply`] naming the
//! file and the reason: an empty file, a malformed header, big-endian payloads, missing or
//! integer coordinates, a truncated payload (more vertices declared than held), data after the
//! declared elements (fewer declared than held), a `format` version other than 1.0, an
//! infinite coordinate (also a `float` written as `1e308`, which overflows to infinity) or one
//! beyond ±100 m (`handover_core::input_limits`), naming the vertex; or no vertex at all. NaN
//! points (how many depth cameras mark "no return") are dropped.
//!
//! Writing produces a `vertex` element with `float` x/y/z, ASCII or binary little-endian.

use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Addable, ElementDef, Encoding, Ply, PropertyAccess, PropertyAccessResult, PropertyDef,
    PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;

use crate::error::CalibError;
use handover_core::Point3;
use handover_core::input_limits::check_coordinates_m;

/// An unorganised point cloud, positions in the frame of the sensor that measured it.
///
/// The sensor frame follows Kinect camera space (x left, y up, z forward, metres), see
/// [`crate::render`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointCloud {
    /// Measured points (m), expressed in the sensor frame.
    pub points_in_sensor: Vec<Point3>,
}

impl PointCloud {
    /// A cloud from a list of points in the sensor frame.
    pub fn new(points_in_sensor: Vec<Point3>) -> Self {
        Self { points_in_sensor }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points_in_sensor.len()
    }

    /// True when the cloud has no point.
    pub fn is_empty(&self) -> bool {
        self.points_in_sensor.is_empty()
    }
}

/// PLY payload encodings this crate writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PlyEncoding {
    /// Human-readable text, one vertex per line.
    Ascii,
    /// Binary little-endian `float` triplets (12 bytes per point), the compact default.
    #[default]
    BinaryLittleEndian,
}

/// One PLY vertex as the parser fills it; every other property is ignored.
#[derive(Debug, Clone, Copy, Default)]
struct PlyVertex {
    x: f64,
    y: f64,
    z: f64,
}

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        self.set_double(name, f64::from(value))
    }
    fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        match name {
            "x" => self.x = value,
            "y" => self.y = value,
            "z" => self.z = value,
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }
    #[allow(clippy::cast_possible_truncation)] // PLY output is `float` by design.
    fn get_float(&self, name: &str) -> Option<f32> {
        match name {
            "x" => Some(self.x as f32),
            "y" => Some(self.y as f32),
            "z" => Some(self.z as f32),
            _ => None,
        }
    }
}

/// Reads a point cloud from a PLY file (see the module docs for what is accepted).
///
/// # Errors
/// [`CalibError::Io`] if the file cannot be opened, [`CalibError::Ply`] for any content problem.
pub fn read_ply(path: &Path) -> Result<PointCloud, CalibError> {
    let file = std::fs::File::open(path).map_err(|source| CalibError::Io {
        path: path.to_owned(),
        source,
    })?;
    read_ply_from(BufReader::new(file), path)
}

/// Reads a point cloud from any reader; `name` is used in error messages only.
///
/// # Errors
/// [`CalibError::Ply`] for any content problem (see the module docs).
pub fn read_ply_from<R: Read>(source: R, name: &Path) -> Result<PointCloud, CalibError> {
    let err = |reason: String| CalibError::Ply {
        path: name.to_owned(),
        reason,
    };
    let mut buffered = BufReader::new(source);
    // An empty file gets its own message rather than a grammar error.
    {
        use std::io::BufRead;
        let head = buffered
            .fill_buf()
            .map_err(|e| err(format!("cannot read: {e}")))?;
        if head.is_empty() {
            return Err(err("the file is empty".to_owned()));
        }
        if !head.starts_with(b"ply") {
            return Err(err(
                "not a PLY file (it does not start with the magic line `ply`)".to_owned(),
            ));
        }
    }
    let mut reader = Reader::new(buffered);
    let parser = Parser::<PlyVertex>::new();
    let header = parser
        .read_header(&mut reader)
        .map_err(|e| err(format!("malformed header: {e}")))?;
    if (header.version.major, header.version.minor) != (1, 0) {
        return Err(err(format!(
            "format version {}.{} is not supported (only PLY 1.0)",
            header.version.major, header.version.minor
        )));
    }
    if header.encoding == Encoding::BinaryBigEndian {
        return Err(err(
            "binary_big_endian payloads are not supported (use ascii or binary_little_endian)"
                .to_owned(),
        ));
    }
    let Some(vertex_def) = header.elements.get("vertex") else {
        return Err(err("no `vertex` element in the header".to_owned()));
    };
    for axis in ["x", "y", "z"] {
        match vertex_def.properties.get(axis) {
            None => return Err(err(format!("the vertex element has no `{axis}` property"))),
            Some(p) => match &p.data_type {
                PropertyType::Scalar(ScalarType::Float | ScalarType::Double) => {}
                other => {
                    return Err(err(format!(
                        "vertex property `{axis}` has type {other:?}; only float or double are supported"
                    )));
                }
            },
        }
    }
    let vertex_count = vertex_def.count;
    let mut points = Vec::new();
    for (key, element_def) in &header.elements {
        let elements = parser
            .read_payload_for_element(&mut reader, element_def, &header)
            .map_err(|e| {
                let what = if e.kind() == std::io::ErrorKind::UnexpectedEof {
                    "truncated payload"
                } else {
                    "malformed payload"
                };
                err(format!("{what} in element `{key}`: {e}"))
            })?;
        if key == "vertex" {
            points = Vec::with_capacity(elements.len());
            for (i, v) in elements.into_iter().enumerate() {
                let p = Point3::new(v.x, v.y, v.z);
                if p.coords.iter().any(|c| c.is_nan()) {
                    continue; // "no return"
                }
                if let Err(reason) = check_coordinates_m("x, y, z", p.coords.as_slice()) {
                    return Err(err(format!(
                        "vertex {i} (counted from 0): {reason}{}",
                        if p.coords.iter().any(|c| c.is_infinite()) {
                            " (a value too large for its type reads as infinite)"
                        } else {
                            ""
                        }
                    )));
                }
                points.push(p);
            }
        }
    }
    // Data after the declared elements: the header declares fewer vertices (or other
    // elements) than the file holds, so what the file means is unclear.
    let mut rest = Vec::new();
    reader
        .get_mut()
        .take(1 << 16)
        .read_to_end(&mut rest)
        .map_err(|e| err(format!("cannot read: {e}")))?;
    let extra = match header.encoding {
        Encoding::Ascii => rest.iter().any(|b| !b.is_ascii_whitespace()),
        _ => !rest.is_empty(),
    };
    if extra {
        let declared = vertex_count;
        return Err(err(format!(
            "data after the last declared element (the header declares {declared} vertices; \
             does the file hold more?)"
        )));
    }
    if points.is_empty() {
        return Err(err("the file holds no finite vertex".to_owned()));
    }
    Ok(PointCloud::new(points))
}

/// Writes a point cloud as PLY (`vertex` element, `float` x/y/z in metres).
///
/// # Errors
/// [`CalibError::Io`] if the file cannot be created or written.
pub fn write_ply(path: &Path, cloud: &PointCloud, encoding: PlyEncoding) -> Result<(), CalibError> {
    let io_err = |source: std::io::Error| CalibError::Io {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io_err)?;
    let mut out = BufWriter::new(file);
    write_ply_to(&mut out, cloud, encoding).map_err(io_err)?;
    out.flush().map_err(io_err)
}

/// Writes a point cloud as PLY into any writer.
///
/// # Errors
/// The writer's I/O error.
pub fn write_ply_to<W: Write>(
    out: &mut W,
    cloud: &PointCloud,
    encoding: PlyEncoding,
) -> std::io::Result<()> {
    let mut ply = Ply::<PlyVertex>::new();
    ply.header.encoding = match encoding {
        PlyEncoding::Ascii => Encoding::Ascii,
        PlyEncoding::BinaryLittleEndian => Encoding::BinaryLittleEndian,
    };
    ply.header
        .comments
        .push("handover_calib point cloud, sensor frame (Kinect camera space: x left, y up, z forward), metres".to_owned());
    let mut vertex = ElementDef::new("vertex".to_owned());
    for axis in ["x", "y", "z"] {
        vertex.properties.add(PropertyDef::new(
            axis.to_owned(),
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    vertex.count = cloud.len();
    ply.header.elements.add(vertex);
    ply.payload.insert(
        "vertex".to_owned(),
        cloud
            .points_in_sensor
            .iter()
            .map(|p| PlyVertex {
                x: p.x,
                y: p.y,
                z: p.z,
            })
            .collect(),
    );
    Writer::<PlyVertex>::new().write_ply_unchecked(out, &ply)?;
    Ok(())
}
