//! One palette for every figure, still, animation and replay: the same thing always has the
//! same colour.
//!
//! - Tests 1–4 (their V_MP sphere, their curves, their paths): red, green, blue, purple
//!   (the paper draws test 1 red and test 3 blue).
//! - Speeds inside one test: shades of the test's hue, dark = fastest (0.6 T), light =
//!   slowest (1.6 T).
//! - Hand: dashed lines / round markers; tool: solid lines / square markers.
//! - Robot links: KUKA orange; human stick figure: slate; V_OS: grey; frames: x red, y green,
//!   z blue.

use plotters::style::RGBColor;

/// Test 1 (index 0) … test 4.
pub const TEST_COLORS: [RGBColor; 4] = [
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(31, 119, 180),
    RGBColor(148, 103, 189),
];
/// A colour for test numbers beyond 4.
pub const OTHER_TEST: RGBColor = RGBColor(127, 127, 127);
/// Robot links.
pub const ROBOT: RGBColor = RGBColor(242, 121, 0);
/// Robot joints (dots on the links).
pub const ROBOT_JOINT: RGBColor = RGBColor(90, 90, 90);
/// Human stick figure (fused skeleton).
pub const HUMAN: RGBColor = RGBColor(52, 73, 94);
/// Sensor A's skeleton view.
pub const SENSOR_A: RGBColor = RGBColor(0, 170, 170);
/// Sensor B's skeleton view.
pub const SENSOR_B: RGBColor = RGBColor(200, 120, 200);
/// The hand (target) marker.
pub const HAND: RGBColor = RGBColor(230, 0, 126);
/// The tool (TCP) marker.
pub const TOOL: RGBColor = RGBColor(20, 20, 20);
/// The operational sphere V_OS.
pub const OS_SPHERE: RGBColor = RGBColor(150, 150, 150);
/// The workbench.
pub const TABLE: RGBColor = RGBColor(181, 148, 110);
/// x axis of a frame triad.
pub const AXIS_X: RGBColor = RGBColor(220, 30, 30);
/// y axis of a frame triad.
pub const AXIS_Y: RGBColor = RGBColor(30, 170, 30);
/// z axis of a frame triad.
pub const AXIS_Z: RGBColor = RGBColor(30, 60, 220);
/// Reference lines (R_H, hand-stop markers).
pub const REFERENCE: RGBColor = RGBColor(110, 110, 110);
/// Our numbers in the timing figure.
pub const OURS: RGBColor = RGBColor(242, 121, 0);
/// The paper's numbers in the timing figure.
pub const PAPER: RGBColor = RGBColor(90, 90, 90);

/// The colour of test `test_index` (1-based).
pub fn test_color(test_index: usize) -> RGBColor {
    test_index
        .checked_sub(1)
        .and_then(|i| TEST_COLORS.get(i).copied())
        .unwrap_or(OTHER_TEST)
}

/// The shade of the test colour for a speed factor: dark for fast (0.6), light for slow (1.6).
pub fn speed_shade(test_index: usize, speed_factor: f64) -> RGBColor {
    let base = test_color(test_index);
    // Map 0.6..1.6 onto -0.45 (darker) .. +0.45 (lighter).
    let s = ((speed_factor - 0.6) / 1.0).clamp(0.0, 1.0) * 0.9 - 0.45;
    let mix = |c: u8| -> u8 {
        let c = f64::from(c);
        let v = if s < 0.0 {
            c * (1.0 + s)
        } else {
            c + (255.0 - c) * s
        };
        v.round().clamp(0.0, 255.0) as u8
    };
    RGBColor(mix(base.0), mix(base.1), mix(base.2))
}

/// `[r, g, b, a]` in 0..1 for the replay (Foxglove colours).
pub fn rgba01(c: RGBColor, a: f64) -> [f64; 4] {
    [
        f64::from(c.0) / 255.0,
        f64::from(c.1) / 255.0,
        f64::from(c.2) / 255.0,
        a,
    ]
}

/// `#rrggbb` for HTML.
pub fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shades_are_ordered_and_distinct() {
        let fast = speed_shade(1, 0.6);
        let slow = speed_shade(1, 1.6);
        let sum = |c: RGBColor| u32::from(c.0) + u32::from(c.1) + u32::from(c.2);
        assert!(sum(fast) < sum(speed_shade(1, 1.0)));
        assert!(sum(speed_shade(1, 1.0)) < sum(slow));
        assert_eq!(test_color(9), OTHER_TEST);
        assert_eq!(hex(TEST_COLORS[0]), "#d62728");
    }
}
