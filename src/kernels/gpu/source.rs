//! Building a kernel's WGSL for one device: the shipped text (with any shared prelude in
//! front), specialised by WGSL `override` constants, which the pipeline sets through
//! `wgpu::PipelineCompilationOptions::constants`. Only what an override cannot express is
//! substituted in the text (the `real` type of the f32 build), and a substitution whose marker
//! is missing is an error: the WGSL has drifted from what the host assumes.

use super::GpuError;

/// One kernel's WGSL as a device compiles it.
#[derive(Clone, Debug, PartialEq)]
pub struct Shader {
    /// The kernel's name (its WGSL file without `.wgsl`), for labels and messages.
    pub name: &'static str,
    /// The source text.
    pub text: String,
    /// Values of the source's `override` declarations, by name.
    pub constants: Vec<(&'static str, f64)>,
}

/// The `real` alias of every kernel as shipped (f64).
pub const REAL_F64: &str = "alias real = f64;";
/// What the f32 build puts in its place.
pub const REAL_F32: &str = "alias real = f32;";

impl Shader {
    /// `parts` joined in order (module scope in WGSL is order-independent, so a shared prelude
    /// can go in front), with no constants set yet.
    pub fn new(name: &'static str, parts: &[&str]) -> Shader {
        Shader {
            name,
            text: parts.concat(),
            constants: Vec::new(),
        }
    }

    /// Replaces `marker`, which must occur exactly once, by `with`.
    pub fn substitute(mut self, marker: &'static str, with: &str) -> Result<Shader, GpuError> {
        let missing = GpuError::MissingMarker {
            shader: self.name,
            marker,
        };
        let at = self.text.find(marker).ok_or_else(|| missing.clone())?;
        if self.text[at + marker.len()..].contains(marker) {
            return Err(missing);
        }
        self.text.replace_range(at..at + marker.len(), with);
        Ok(self)
    }

    /// The build for the device's precision: as shipped, or with `real` as f32.
    pub fn for_precision(self, f64: bool) -> Result<Shader, GpuError> {
        if f64 {
            // Checked all the same, so that both builds fail alike when the text drifts.
            return self.substitute(REAL_F64, REAL_F64);
        }
        self.substitute(REAL_F64, REAL_F32)
    }

    /// Sets the override `name` to `value` (bools as 0 or 1, as wgpu takes them).
    pub fn constant(mut self, name: &'static str, value: f64) -> Shader {
        self.constants.retain(|(n, _)| *n != name);
        self.constants.push((name, value));
        self
    }

    /// The value the host sets for override `name`, if any.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.constants.iter().find(|(n, _)| *n == name).map(|&(_, v)| v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_or_repeated_marker_is_an_error() {
        let s = Shader::new("k", &["alias real = f64;\n", "fn f() {}\n"]);
        assert_eq!(
            s.clone().for_precision(false).unwrap().text,
            "alias real = f32;\nfn f() {}\n"
        );
        assert_eq!(s.clone().for_precision(true).unwrap(), s);
        let drifted = Shader::new("k", &["alias real = f64 ;\n"]);
        let err = drifted.for_precision(false).unwrap_err();
        assert!(err.to_string().contains("alias real = f64;"), "{err}");
        let twice = Shader::new("k", &["alias real = f64;\n", "alias real = f64;\n"]);
        assert!(twice.for_precision(true).is_err());
    }

    #[test]
    fn constants_are_set_once_each() {
        let s = Shader::new("k", &[""])
            .constant("A", 1.0)
            .constant("B", 2.0)
            .constant("A", 3.0);
        assert_eq!(s.constants, [("B", 2.0), ("A", 3.0)]);
        assert_eq!(s.value("A"), Some(3.0));
        assert_eq!(s.value("C"), None);
    }
}
