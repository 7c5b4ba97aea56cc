//! JSON schemas (`jsonschema` encoding) of the messages in the replay.
//!
//! The `foxglove.*` schemas describe Foxglove's published message types with the field
//! names and types of <https://github.com/foxglove/schemas> (MIT license; `schemas/jsonschema/`
//! there: `SceneUpdate`, `SceneEntity`, `SpherePrimitive`, `CylinderPrimitive`,
//! `LinePrimitive`, `FrameTransforms`, ...). They are built here by code rather than copied:
//! Foxglove recognises the types by schema *name* (`foxglove.SceneUpdate`) and reads the
//! fields by name, so these schemas only have to match the field names and types, which the
//! tests check. Inline definitions, no `$ref` (Foxglove's JSON-schema reader does not follow
//! references). Enum fields (`LineType`, `SceneEntityDeletionType`) are integers.
//!
//! The `handover.*` schemas are ours (joint states, controller status, run information).

use serde_json::{Value, json};

fn num(desc: &str) -> Value {
    json!({"type": "number", "description": desc})
}

fn obj(title: &str, desc: &str, props: Value) -> Value {
    json!({"title": title, "description": desc, "type": "object", "properties": props})
}

fn array(items: Value, desc: &str) -> Value {
    json!({"type": "array", "items": items, "description": desc})
}

fn time(desc: &str) -> Value {
    json!({"type": "object", "title": "time", "description": desc, "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
    }})
}

fn duration(desc: &str) -> Value {
    json!({"type": "object", "title": "duration", "description": desc, "properties": {
        "sec": {"type": "integer"},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}
    }})
}

/// An object with one number field per letter of `names` (`"xyz"`), each described by
/// `describe`.
fn per_letter(title: &str, desc: &str, names: &str, describe: fn(char) -> String) -> Value {
    let props: serde_json::Map<String, Value> = names
        .chars()
        .map(|c| (c.to_string(), num(&describe(c))))
        .collect();
    obj(title, desc, Value::Object(props))
}

fn vector3(desc: &str) -> Value {
    per_letter("foxglove.Vector3", desc, "xyz", |c| {
        format!("{c} coordinate length")
    })
}

fn point3(desc: &str) -> Value {
    per_letter("foxglove.Point3", desc, "xyz", |c| {
        format!("{c} coordinate position")
    })
}

fn quaternion(desc: &str) -> Value {
    per_letter("foxglove.Quaternion", desc, "xyzw", |c| {
        format!("{c} value")
    })
}

fn color(desc: &str) -> Value {
    per_letter("foxglove.Color", desc, "rgba", |c| {
        let name = match c {
            'r' => "Red",
            'g' => "Green",
            'b' => "Blue",
            _ => "Alpha",
        };
        format!("{name} value between 0 and 1")
    })
}

fn pose(desc: &str) -> Value {
    obj(
        "foxglove.Pose",
        desc,
        json!({
            "position": vector3("Point denoting position in 3D space"),
            "orientation": quaternion("Quaternion denoting orientation in 3D space")
        }),
    )
}

fn bool_(desc: &str) -> Value {
    json!({"type": "boolean", "description": desc})
}

fn string(desc: &str) -> Value {
    json!({"type": "string", "description": desc})
}

/// Adds the fields a line and a triangle list share to `props`: the points, one colour,
/// per-point colours and indices.
fn with_vertices(mut props: Value, points: &str, one_color: &str, colors: &str) -> Value {
    props["points"] = array(
        point3("A point representing a position in 3D space"),
        points,
    );
    props["color"] = color(one_color);
    props["colors"] = array(color("A color in RGBA format"), colors);
    props["indices"] = array(
        json!({"type": "integer", "minimum": 0}),
        "Indices into the points and colors arrays",
    );
    props
}

fn line_primitive() -> Value {
    obj(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        with_vertices(
            json!({
                "type": {"type": "integer", "description": "foxglove.LineType: 0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"},
                "pose": pose("Origin of lines relative to reference frame"),
                "thickness": num("Line thickness"),
                "scale_invariant": bool_("Whether thickness is in screen pixels (true) or world units (false)")
            }),
            "Points along the line",
            "Solid color to use for the whole line",
            "Per-point colors",
        ),
    )
}

fn triangle_primitive() -> Value {
    obj(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        with_vertices(
            json!({"pose": pose("Origin of triangles relative to reference frame")}),
            "Vertices to use for triangles",
            "Solid color to use for the whole shape",
            "Per-vertex colors",
        ),
    )
}

fn scene_entity() -> Value {
    let arrow = obj(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        json!({
            "pose": pose("Position of the arrow's tail and orientation of the arrow"),
            "shaft_length": num("Length of the arrow shaft"),
            "shaft_diameter": num("Diameter of the arrow shaft"),
            "head_length": num("Length of the arrow head"),
            "head_diameter": num("Diameter of the arrow head"),
            "color": color("Color of the arrow")
        }),
    );
    let cube = obj(
        "foxglove.CubePrimitive",
        "A primitive representing a cube or rectangular prism",
        json!({
            "pose": pose("Position of the center of the cube and orientation of the cube"),
            "size": vector3("Size of the cube along each axis"),
            "color": color("Color of the cube")
        }),
    );
    let sphere = obj(
        "foxglove.SpherePrimitive",
        "A primitive representing a sphere or ellipsoid",
        json!({
            "pose": pose("Position of the center of the sphere and orientation of the sphere"),
            "size": vector3("Size (diameter) of the sphere along each axis"),
            "color": color("Color of the sphere")
        }),
    );
    let cylinder = obj(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        json!({
            "pose": pose("Position of the center of the cylinder and orientation of the cylinder"),
            "size": vector3("Size of the cylinder's bounding box"),
            "bottom_scale": num("0-1, ratio of the diameter of the cylinder's bottom face (min z) to the bottom of the bounding box"),
            "top_scale": num("0-1, ratio of the diameter of the cylinder's top face (max z) to the top of the bounding box"),
            "color": color("Color of the cylinder")
        }),
    );
    let (line, triangle) = (line_primitive(), triangle_primitive());
    let text = obj(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        json!({
            "pose": pose("Position of the center of the text box and orientation of the text"),
            "billboard": bool_("Whether the text should respect pose.orientation (false) or always face the camera (true)"),
            "font_size": num("Font size (height of one line of text)"),
            "scale_invariant": bool_("Whether font_size is in screen pixels (true) or world units (false)"),
            "color": color("Color of the text"),
            "text": string("Text")
        }),
    );
    let model = obj(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        json!({
            "pose": pose("Origin of model relative to reference frame"),
            "scale": vector3("Scale factor to apply to the model along each axis"),
            "color": color("Solid color to use for the whole model if override_color is true"),
            "override_color": bool_("Whether to use the color specified in color instead of any materials embedded in the original model"),
            "url": string("URL pointing to model file"),
            "media_type": string("Media type of embedded model"),
            "data": {"type": "string", "contentEncoding": "base64", "description": "Embedded model"}
        }),
    );
    let kv = obj(
        "foxglove.KeyValuePair",
        "A key with its associated value",
        json!({
            "key": string("Key"), "value": string("Value")
        }),
    );
    obj(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene",
        json!({
            "timestamp": time("Timestamp of the entity"),
            "frame_id": string("Frame of reference"),
            "id": string("Identifier for the entity"),
            "lifetime": duration("Length of time after which the entity should be automatically removed; zero means forever"),
            "frame_locked": bool_("Whether the entity should follow the frame_id frame as it moves"),
            "metadata": array(kv, "Additional user-provided metadata"),
            "arrows": array(arrow, "Arrow primitives"),
            "cubes": array(cube, "Cube primitives"),
            "spheres": array(sphere, "Sphere primitives"),
            "cylinders": array(cylinder, "Cylinder primitives"),
            "lines": array(line, "Line primitives"),
            "triangles": array(triangle, "Triangle list primitives"),
            "texts": array(text, "Text primitives"),
            "models": array(model, "Model primitives")
        }),
    )
}

/// `foxglove.SceneUpdate`.
pub fn scene_update() -> Value {
    let deletion = obj(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        json!({
            "timestamp": time("Timestamp of the deletion"),
            "type": {"type": "integer", "description": "foxglove.SceneEntityDeletionType: 0 MATCHING_ID, 1 ALL"},
            "id": string("Identifier which must match if type is MATCHING_ID")
        }),
    );
    let mut v = obj(
        "foxglove.SceneUpdate",
        "An update to the entities displayed in a 3D scene",
        json!({
            "deletions": array(deletion, "Scene entities to delete"),
            "entities": array(scene_entity(), "Scene entities to add or replace")
        }),
    );
    v["$comment"] =
        json!("Field names and types of foxglove/schemas (MIT); built by handover_report");
    v
}

/// `foxglove.FrameTransforms`.
pub fn frame_transforms() -> Value {
    let tf = obj(
        "foxglove.FrameTransform",
        "A transform between two reference frames in 3D space",
        json!({
            "timestamp": time("Timestamp of transform"),
            "parent_frame_id": string("Name of the parent frame"),
            "child_frame_id": string("Name of the child frame"),
            "translation": vector3("Translation component of the transform"),
            "rotation": quaternion("Rotation component of the transform")
        }),
    );
    let mut v = obj(
        "foxglove.FrameTransforms",
        "An array of FrameTransform messages",
        json!({
            "transforms": array(tf, "Array of transforms")
        }),
    );
    v["$comment"] =
        json!("Field names and types of foxglove/schemas (MIT); built by handover_report");
    v
}

/// `handover.JointState`: the arm's joint positions and velocities.
pub fn joint_state() -> Value {
    obj(
        "handover.JointState",
        "Joint positions (rad) and velocities (rad/s) of the arm, after the servo step",
        json!({
            "timestamp": time("Simulation time of the tick"),
            "run": string("Run name"),
            "name": array(json!({"type": "string"}), "Joint names, base first"),
            "position": array(json!({"type": "number"}), "Joint positions (rad)"),
            "velocity": array(json!({"type": "number"}), "Joint velocities (rad/s)")
        }),
    )
}

/// `handover.ControllerStatus`: what the controller did in one tick.
pub fn controller_status() -> Value {
    obj(
        "handover.ControllerStatus",
        "The controller's status and the safety numbers of one tick",
        json!({
            "timestamp": time("Simulation time of the tick"),
            "run": string("Run name"),
            "tick": {"type": "integer", "minimum": 0, "description": "Tick index"},
            "status": string("Rule that governed the command (snake_case ControlStatus name)"),
            "speed_capped": bool_("True when the TCP cap or a joint speed limit scaled the command"),
            "fusion_status": string("Which sensors contributed: both, only_a, only_b, stale"),
            "distance_m": num("Distance true hand to tool (m)"),
            "tcp_speed_m_s": num("TCP linear speed (m/s)"),
            "min_body_distance_m": num("Minimum robot-body surface distance (m)"),
            "ssm_margin_m": num("Separation minus the protective separation distance (m)")
        }),
    )
}

/// `handover.RunInfo`: published once when a run starts on the replay clock.
pub fn run_info() -> Value {
    obj(
        "handover.RunInfo",
        "Which run starts here",
        json!({
            "timestamp": time("Replay time at which the run starts"),
            "run": string("Run name"),
            "test_index": {"type": "integer", "description": "Test / meeting point, 1..4"},
            "speed_factor": num("Speed factor × T"),
            "reach_duration_s": num("T (s)"),
            "offset_ns": {"type": "integer", "minimum": 0, "description": "Replay time of the run's t = 0 (ns)"}
        }),
    )
}
