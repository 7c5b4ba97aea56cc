//! Names that become file or folder names (sensor names in pose files and layouts, test
//! and set names of a scenario), checked in one place so that no input can make a command
//! write outside its output folder.

/// Longest accepted name, in bytes (the common file-name limit of Linux, macOS and Windows).
pub const MAX_FILE_NAME_BYTES: usize = 255;

/// Checks that `name` can be used as one path component inside an output folder:
/// non-empty, at most [`MAX_FILE_NAME_BYTES`] bytes, no path separator (`/`, `\`), no `..`,
/// not `.`, no NUL or other control character, and no leading or trailing whitespace.
///
/// # Errors
/// A message quoting the name and saying what is wrong; the caller adds the file and key.
///
/// # Examples
/// ```
/// use handover_core::names::check_file_name;
/// assert!(check_file_name("sensor_a").is_ok());
/// assert!(check_file_name("../../escaped").unwrap_err().contains("path separator"));
/// ```
pub fn check_file_name(name: &str) -> Result<(), String> {
    let reason = if name.is_empty() {
        Some("is empty")
    } else if name.len() > MAX_FILE_NAME_BYTES {
        Some("is longer than 255 bytes")
    } else if name.contains(['/', '\\']) {
        Some("contains a path separator ('/' or '\\')")
    } else if name.contains("..") || name == "." {
        Some("contains '..' or is '.'")
    } else if name.chars().any(char::is_control) {
        Some("contains a control character")
    } else if name.trim() != name {
        Some("starts or ends with whitespace")
    } else {
        None
    };
    match reason {
        None => Ok(()),
        Some(r) => Err(format!(
            "name {:?} {r}; a name used as a file name must be non-empty and hold no path \
             separator, '..' or control character",
            name.chars().take(80).collect::<String>()
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_plain_names_and_refuses_paths() {
        for ok in ["sensor_a", "test1", "kinect-A.2", "minimum_jerk", "a b"] {
            assert!(check_file_name(ok).is_ok(), "{ok}");
        }
        for (bad, why) in [
            ("", "empty"),
            ("../../escaped", "path separator"),
            ("a/b", "path separator"),
            ("a\\b", "path separator"),
            ("..", "'..'"),
            (".", "'..'"),
            ("a\0b", "control"),
            ("a\nb", "control"),
            (" a", "whitespace"),
        ] {
            let e = check_file_name(bad).unwrap_err();
            assert!(e.contains(why), "{bad:?}: {e}");
        }
        assert!(check_file_name(&"x".repeat(256)).is_err());
        assert!(check_file_name(&"x".repeat(255)).is_ok());
    }
}
