//! Prints the materials and meshes oit reads from a glTF file:
//! `cargo run --release --example inspect_gltf -- scenes/AlphaBlendModeTest.glb`.

fn main() -> oit::Result<()> {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/Duck.glb".into());
    let scene = oit::scene::gltf::load(std::path::Path::new(&path))?;
    for (i, m) in scene.materials.iter().enumerate() {
        println!(
            "material {i} '{}': {:?}, alpha {:?}, base {:?}, texture {:?}",
            m.name,
            m.illumination,
            m.alpha_mode,
            m.base_color.to_array(),
            m.base_color_texture
        );
    }
    for m in &scene.meshes {
        println!(
            "{}: {} triangles, material {}",
            m.name,
            m.indices.len(),
            m.material
        );
    }
    println!("camera: {:?}", scene.camera);
    Ok(())
}
