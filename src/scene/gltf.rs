//! glTF import (being written).
/// Loads a glTF file.
pub fn load(path: &std::path::Path) -> crate::Result<super::Scene> {
    Err(crate::Error::Gltf {
        file: path.display().to_string(),
        location: String::new(),
        message: "not yet".into(),
    })
}
