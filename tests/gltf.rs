//! glTF import: the two shared sample files (counts read off their JSON),
//! hand-written minimal files whose flattened result is known exactly, and
//! bad input that must be an `Err` naming the problem, never a panic.

use glam::{Vec3, Vec4};
use oit::scene::gltf::{load, load_slice, load_slice_with_report, load_with_report};
use oit::scene::{AlphaMode, Scene, Wrap};
use serde_json::{json, Value};
use std::path::Path;

const DUCK: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/Duck.glb");
const ALPHA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/AlphaBlendModeTest.glb");

fn check_geometry(scene: &Scene) {
    for m in &scene.meshes {
        for n in &m.normals {
            // Renormalised in f32: a few ulps off 1.
            assert!(
                (n.length() - 1.0).abs() < 1e-5,
                "{}: normal {n} not unit",
                m.name
            );
        }
    }
    let (lo, hi) = scene.bounds().expect("non-empty scene");
    assert!(
        lo.is_finite() && hi.is_finite() && lo.cmplt(hi).all(),
        "bounds {lo} {hi}"
    );
    scene.validate().unwrap();
}

#[test]
fn duck_loads_opaque_and_textured() {
    let (scene, report) = load_with_report(Path::new(DUCK)).unwrap();
    // From the file's JSON: one node with mesh LOD3spShape, index accessor of
    // 12636 indices, POSITION of 2399 vertices.
    assert_eq!(scene.meshes.len(), 1);
    assert_eq!(scene.triangle_count(), 4212);
    let mesh = &scene.meshes[0];
    assert_eq!(mesh.positions.len(), 2399);
    assert_eq!(mesh.name, "node 2 / mesh 'LOD3spShape' primitive 0");
    assert!(mesh.uvs.is_some());
    assert_eq!(scene.materials.len(), 1);
    let mat = &scene.materials[mesh.material];
    assert_eq!(mat.name, "blinn3-fx");
    assert_eq!(mat.alpha_mode, AlphaMode::Opaque);
    assert!(!mat.double_sided && !mat.unlit);
    let tex = &scene.textures[mat.base_color_texture.expect("textured")];
    assert!(tex.width > 0 && tex.height > 0);
    assert_eq!((tex.wrap_u, tex.wrap_v), (Wrap::Repeat, Wrap::Repeat));
    assert!(tex
        .texels
        .iter()
        .all(|t| t.is_finite() && t.min_element() >= 0.0 && t.max_element() <= 1.0));
    // The duck is yellow: red and green dominate blue on average.
    let mean = tex.texels.iter().copied().sum::<Vec4>() / tex.texels.len() as f32;
    assert!(mean.x > mean.z && mean.y > mean.z, "mean texel {mean}");
    let cam = scene.camera.expect("Duck has a perspective camera");
    // The file's yfov to the 7 digits written here: 1e-6 is that rounding.
    assert!((cam.yfov - 0.660_592_6).abs() < 1e-6 && cam.znear == 1.0 && cam.zfar == 10000.0);
    assert!(scene.lights.is_empty());
    assert_eq!(report.degenerate_triangles_skipped, 0);
    assert!(report.skipped_primitives.is_empty(), "{report:?}");
    check_geometry(&scene);
}

#[test]
fn alpha_blend_mode_test_materials() {
    let (scene, report) = load_with_report(Path::new(ALPHA)).unwrap();
    // Nine mesh nodes; 30 + 5 * 2 + 16 + 2 + 3 triangles.
    assert_eq!(scene.meshes.len(), 9);
    assert_eq!(scene.triangle_count(), 61);
    let mat = |name: &str| {
        scene
            .materials
            .iter()
            .find(|m| m.name == name)
            .unwrap_or_else(|| panic!("no material {name}"))
    };
    assert_eq!(mat("MatBlend").alpha_mode, AlphaMode::Blend);
    assert_eq!(
        mat("MatCutoff25").alpha_mode,
        AlphaMode::Mask { cutoff: 0.25 }
    );
    assert_eq!(
        mat("MatCutoff75").alpha_mode,
        AlphaMode::Mask { cutoff: 0.75 }
    );
    assert_eq!(
        mat("MatCutoffDefault").alpha_mode,
        AlphaMode::Mask { cutoff: 0.5 }
    );
    assert_eq!(mat("MatOpaque").alpha_mode, AlphaMode::Opaque);
    assert_eq!(mat("MatBed").alpha_mode, AlphaMode::Opaque);
    assert!(mat("MatBlend").double_sided && !mat("MatBed").double_sided);
    for name in ["MatBlend", "MatCutoff25", "MatCutoff75", "MatCutoffDefault"] {
        let tex = &scene.textures[mat(name).base_color_texture.expect("textured")];
        let (lo, hi) = tex
            .texels
            .iter()
            .fold((1f32, 0f32), |(lo, hi), t| (lo.min(t.w), hi.max(t.w)));
        assert!(
            lo < 0.1 && hi > 0.9,
            "{name}: texture alpha spans [{lo}, {hi}], expected a gradient"
        );
    }
    let blend = scene
        .meshes
        .iter()
        .find(|m| m.name.starts_with("node 'TestBlend'"))
        .unwrap();
    assert_eq!(
        blend.name,
        "node 'TestBlend' / mesh 'TestBlendMesh' primitive 0"
    );
    // The file's camera has no zfar: derived from the bounds, beyond every corner.
    let cam = scene.camera.expect("camera");
    let (lo, hi) = scene.bounds().unwrap();
    assert!(
        cam.zfar > cam.znear
            && cam.zfar >= cam.eye.distance(lo)
            && cam.zfar >= cam.eye.distance(hi)
    );
    assert_eq!(report.degenerate_triangles_skipped, 0);
    check_geometry(&scene);
}

#[test]
fn load_slice_matches_load() {
    for path in [DUCK, ALPHA] {
        let a = load(Path::new(path)).unwrap();
        let b = load_slice(&std::fs::read(path).unwrap(), &a.name).unwrap();
        assert_eq!(a, b, "{path}");
    }
}

// ---------------------------------------------------------------- bad GLB

fn expect_err(r: oit::Result<Scene>, needle: &str) -> String {
    let msg = match r {
        Ok(_) => panic!("loaded, expected an error containing '{needle}'"),
        Err(e) => e.to_string(),
    };
    assert!(
        msg.contains(needle),
        "error '{msg}' does not contain '{needle}'"
    );
    msg
}

#[test]
fn empty_and_garbage_bytes_are_errors() {
    expect_err(load_slice(b"", "empty"), "empty input");
    expect_err(load_slice(b"glTF", "t"), "truncated GLB header");
    expect_err(load_slice(b"\x00\x01\x02garbage", "g"), "JSON");
    expect_err(load_slice(b"{}", "j"), "JSON");
    expect_err(
        load_slice(b"{\"asset\":{\"version\":\"1.0\"}}", "v"),
        "version '1.0'",
    );
}

#[test]
fn truncated_duck_is_an_error() {
    let bytes = std::fs::read(DUCK).unwrap();
    let n = bytes.len();
    for cut in [0, 3, 4, 11, 12, 19, 20, 100, 2131, n / 2, n - 4, n - 1] {
        let r = load_slice(&bytes[..cut], "cut");
        assert!(r.is_err(), "cut at {cut} loaded");
    }
    expect_err(load_slice(&bytes[..n / 2], "half"), "truncated");
    // Cuts with the GLB and BIN lengths patched to match, so that parsing
    // gets past the container to the buffer and accessor checks.
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let bin_header = 20 + json_len;
    for cut in [bin_header + 8, bin_header + 1000, n / 2, n - 4] {
        let mut b = bytes[..cut].to_vec();
        b[8..12].copy_from_slice(&(cut as u32).to_le_bytes());
        b[bin_header..bin_header + 4]
            .copy_from_slice(&((cut - bin_header - 8) as u32).to_le_bytes());
        expect_err(load_slice(&b, "patched"), "byteLength");
    }
}

#[test]
fn corrupted_duck_json_is_an_error() {
    let bytes = std::fs::read(DUCK).unwrap();
    let mut b = bytes.clone();
    b[20] = b'['; // the JSON object's opening brace
    expect_err(load_slice(&b, "corrupt"), "JSON");
    let mut b = bytes.clone();
    b[40..48].copy_from_slice(b"\xff\xfe\x00\x01\"]}{");
    expect_err(load_slice(&b, "corrupt"), "JSON");
}

/// Every single-byte corruption of the Duck's JSON chunk, at a stride:
/// never a panic; an error with a message, or a scene that passes
/// validation (what a loaded scene promises the renderers). Some must be
/// errors (a changed brace, quote or key name breaks the document).
#[test]
fn corrupted_duck_json_fails_cleanly_or_loads_a_valid_scene() {
    let bytes = std::fs::read(DUCK).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let (mut errors, mut scenes) = (0, 0);
    for i in (20..20 + json_len).step_by(7) {
        let mut b = bytes.clone();
        b[i] = b[i].wrapping_add(1);
        match load_slice(&b, "flip") {
            Ok(s) => {
                s.validate()
                    .unwrap_or_else(|e| panic!("byte {i}: loaded an invalid scene: {e}"));
                scenes += 1;
            }
            Err(e) => {
                assert!(!e.to_string().is_empty(), "byte {i}");
                errors += 1;
            }
        }
    }
    println!("{errors} errors, {scenes} scenes");
    assert!(errors > 0 && scenes > 0, "{errors} errors, {scenes} scenes");
}

// ------------------------------------------------------ hand-written glTF

fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = c
            .iter()
            .enumerate()
            .fold(0u32, |n, (i, &b)| n | (b as u32) << (16 - 8 * i));
        for i in 0..=c.len() {
            s.push(A[(n >> (18 - 6 * i) & 63) as usize] as char);
        }
        s.push_str(&"=".repeat(3 - c.len()));
    }
    s
}

/// A one-mesh glTF: buffer view 0 holds `positions`, view 1 `indices` (u32);
/// accessor 0 is POSITION, accessor 1 the indices; one node (named 'tri')
/// with mesh 0 ('m') and material 0 ('mat'). `edit` changes the JSON.
fn minimal(positions: &[[f32; 3]], indices: &[u32], edit: impl FnOnce(&mut Value)) -> Vec<u8> {
    let mut buf: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let pos_len = buf.len();
    buf.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    let mut doc = json!({
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": buf.len(), "uri": format!("data:application/octet-stream;base64,{}", base64(&buf))}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos_len},
            {"buffer": 0, "byteOffset": pos_len, "byteLength": buf.len() - pos_len}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3"},
            {"bufferView": 1, "componentType": 5125, "count": indices.len(), "type": "SCALAR"}
        ],
        "materials": [{"name": "mat"}],
        "meshes": [{"name": "m", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}],
        "nodes": [{"name": "tri", "mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0
    });
    edit(&mut doc);
    serde_json::to_vec(&doc).unwrap()
}

const TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

#[test]
fn minimal_triangle_loads() {
    let scene = load_slice(&minimal(&TRI, &[0, 1, 2], |_| {}), "tri").unwrap();
    assert_eq!(scene.meshes.len(), 1);
    let m = &scene.meshes[0];
    assert_eq!(m.name, "node 'tri' / mesh 'm' primitive 0");
    assert_eq!(m.indices, vec![[0, 1, 2]]);
    assert_eq!(m.normals, vec![Vec3::Z; 3], "computed from the winding");
    assert_eq!(scene.camera, None);
    assert!(scene.lights.is_empty());
}

#[test]
fn accessor_out_of_bounds_of_its_view() {
    let b = minimal(&TRI, &[0, 1, 2], |d| d["accessors"][0]["count"] = json!(4));
    let msg = expect_err(load_slice(&b, "oob"), "out of bounds of buffer view 0");
    assert!(
        msg.contains("node 'tri' / mesh 'm' primitive 0: POSITION"),
        "{msg}"
    );
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["accessors"][0]["byteOffset"] = json!(4)
    });
    expect_err(load_slice(&b, "oob"), "out of bounds");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["bufferViews"][1]["byteLength"] = json!(1000)
    });
    expect_err(load_slice(&b, "oob"), "exceeds buffer 0");
    let b = minimal(&TRI, &[0, 1, 2], |d| d["accessors"][0]["count"] = json!(0));
    expect_err(load_slice(&b, "zero"), "count 0");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = json!(7)
    });
    expect_err(
        load_slice(&b, "missing accessor"),
        "accessor 7 does not exist",
    );
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["buffers"][0]["byteLength"] = json!(10_000)
    });
    expect_err(load_slice(&b, "short buffer"), "byteLength is 10000");
}

#[test]
fn index_out_of_range() {
    let b = minimal(&TRI, &[0, 1, 3], |_| {});
    let msg = expect_err(load_slice(&b, "idx"), "index 3 out of range (3 vertices)");
    assert!(
        msg.contains("primitive 0") && msg.contains("triangle 0"),
        "{msg}"
    );
}

#[test]
fn nan_position() {
    let b = minimal(
        &[[0.0, 0.0, 0.0], [f32::NAN, 0.0, 0.0], [0.0, 1.0, 0.0]],
        &[0, 1, 2],
        |_| {},
    );
    let msg = expect_err(load_slice(&b, "nan"), "non-finite position");
    assert!(
        msg.contains("vertex 1") && msg.contains("node 'tri'"),
        "{msg}"
    );
}

#[test]
fn missing_position() {
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["meshes"][0]["primitives"][0]["attributes"] = json!({"NORMAL": 0})
    });
    let msg = expect_err(load_slice(&b, "nopos"), "no POSITION attribute");
    assert!(msg.contains("mesh 'm' primitive 0"), "{msg}");
}

#[test]
fn missing_texture_index() {
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["materials"][0]["pbrMetallicRoughness"] = json!({"baseColorTexture": {"index": 5}});
    });
    let msg = expect_err(
        load_slice(&b, "notex"),
        "base colour texture 5 does not exist",
    );
    assert!(msg.contains("material 'mat'"), "{msg}");
}

#[test]
fn degenerate_triangles_are_errors() {
    let b = minimal(
        &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]],
        &[0, 1, 2],
        |_| {},
    );
    let msg = expect_err(load_slice(&b, "flat"), "zero area");
    assert!(
        msg.contains("triangle 0") && msg.contains("primitive 0"),
        "{msg}"
    );
    let b = minimal(&TRI, &[0, 1, 2, 0, 1, 1], |_| {});
    expect_err(
        load_slice(&b, "rep"),
        "triangle 1 (vertices 0 1 1): repeated vertex index",
    );
    // A zero scale makes a good triangle degenerate in world space.
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["nodes"][0]["scale"] = json!([1.0, 0.0, 1.0])
    });
    expect_err(load_slice(&b, "squashed"), "zero area in world space");
}

#[test]
fn other_bad_references_are_errors() {
    let b = minimal(&TRI, &[0, 1, 2], |d| d["nodes"][0]["children"] = json!([0]));
    expect_err(load_slice(&b, "cycle"), "reached twice");
    let b = minimal(&TRI, &[0, 1, 2], |d| d["scene"] = json!(3));
    expect_err(load_slice(&b, "scene"), "default scene 3 does not exist");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["meshes"][0]["primitives"][0]["material"] = json!(9)
    });
    expect_err(load_slice(&b, "mat"), "material 9 does not exist");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["buffers"][0]["uri"] = json!("ext.bin")
    });
    expect_err(load_slice(&b, "ext"), "external URI 'ext.bin'");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["buffers"][0]["uri"] = json!("%FF.bin")
    });
    expect_err(load_slice(&b, "pct"), "external URI");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["buffers"][0]["uri"] = json!("data:;base64,@@@@")
    });
    expect_err(load_slice(&b, "b64"), "invalid base64");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["cameras"] = json!([{"type": "perspective", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 10}}]);
        d["nodes"][0]["camera"] = json!(0);
    });
    expect_err(load_slice(&b, "cam"), "without its perspective properties");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["images"] = json!([{}]);
        d["textures"] = json!([{"source": 0}]);
        d["materials"][0]["pbrMetallicRoughness"] = json!({"baseColorTexture": {"index": 0}});
    });
    expect_err(load_slice(&b, "img"), "neither a URI nor a buffer view");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["extensionsRequired"] = json!(["KHR_draco_mesh_compression"])
    });
    expect_err(load_slice(&b, "draco"), "KHR_draco_mesh_compression");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["meshes"][0]["primitives"][0]["mode"] = json!(99)
    });
    expect_err(load_slice(&b, "mode"), "unknown primitive mode");
}

#[test]
fn hierarchy_is_flattened() {
    // Parent translates by (1, 2, 3) and scales by 2 through its child; the
    // child holds the mesh: world = T * S, so p -> 2 p + (1, 2, 3).
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["nodes"] = json!([
            {"name": "parent", "translation": [1.0, 2.0, 3.0], "children": [1]},
            {"name": "child", "scale": [2.0, 2.0, 2.0], "mesh": 0}
        ]);
    });
    let scene = load_slice(&b, "tree").unwrap();
    let m = &scene.meshes[0];
    assert_eq!(m.name, "node 'child' / mesh 'm' primitive 0");
    let want = [
        Vec3::new(1.0, 2.0, 3.0),
        Vec3::new(3.0, 2.0, 3.0),
        Vec3::new(1.0, 4.0, 3.0),
    ];
    assert_eq!(m.positions, want, "exact: scale 2 and small integers");

    // A quarter turn about Z on the parent: (x, y) -> (-y, x), applied after the child's scale.
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        let h = std::f32::consts::FRAC_1_SQRT_2;
        d["nodes"] = json!([
            {"rotation": [0.0, 0.0, h, h], "translation": [1.0, 0.0, 0.0], "children": [1]},
            {"scale": [2.0, 2.0, 2.0], "mesh": 0}
        ]);
        d["scenes"] = json!([]);
        d.as_object_mut().unwrap().remove("scene");
    });
    let scene = load_slice(&b, "rot").unwrap();
    let m = &scene.meshes[0];
    assert_eq!(
        m.name, "node 1 / mesh 'm' primitive 0",
        "no scene: root nodes are walked"
    );
    let want = [
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(1.0, 2.0, 0.0),
        Vec3::new(-1.0, 0.0, 0.0),
    ];
    for (p, w) in m.positions.iter().zip(want) {
        // f32 rotation of length-2 vectors: a few ulps.
        assert!(p.distance(w) < 1e-6, "{p} vs {w}");
    }
}

#[test]
fn mirrored_node_keeps_front_faces_front() {
    let normals = [[0.0f32, 0.0, 1.0]; 3];
    for with_normals in [false, true] {
        let b = minimal(&TRI, &[0, 1, 2], |d| {
            d["nodes"][0]["scale"] = json!([-1.0, 1.0, 1.0]);
            if with_normals {
                // Append NORMAL data as a second buffer.
                let bytes: Vec<u8> = normals
                    .iter()
                    .flatten()
                    .flat_map(|f| f.to_le_bytes())
                    .collect();
                d["buffers"].as_array_mut().unwrap().push(json!({
                    "byteLength": bytes.len(), "uri": format!("data:application/octet-stream;base64,{}", base64(&bytes))
                }));
                d["bufferViews"]
                    .as_array_mut()
                    .unwrap()
                    .push(json!({"buffer": 1, "byteLength": bytes.len()}));
                d["accessors"].as_array_mut().unwrap().push(
                    json!({"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3"}),
                );
                d["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = json!(2);
            }
        });
        let scene = load_slice(&b, "mirror").unwrap();
        let m = &scene.meshes[0];
        assert_eq!(m.indices, vec![[0, 2, 1]], "two indices swapped");
        let [a, b, c] = m.indices[0].map(|i| m.positions[i as usize]);
        let face = (b - a).cross(c - a).normalize();
        assert_eq!(face, Vec3::Z);
        assert_eq!(m.normals, vec![Vec3::Z; 3], "with_normals = {with_normals}");
    }
}

#[test]
fn non_indexed_strips_fans_and_points() {
    let quad = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    ];
    let no_indices = |mode: u32| {
        move |d: &mut Value| {
            let p = &mut d["meshes"][0]["primitives"][0];
            p.as_object_mut().unwrap().remove("indices");
            p["mode"] = json!(mode);
        }
    };
    let scene = load_slice(&minimal(&TRI, &[0, 1, 2], no_indices(4)), "plain").unwrap();
    assert_eq!(scene.meshes[0].indices, vec![[0, 1, 2]]);
    let scene = load_slice(&minimal(&quad, &[0], no_indices(5)), "strip").unwrap();
    assert_eq!(scene.meshes[0].indices, vec![[0, 1, 2], [2, 1, 3]]);
    let fan = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let scene = load_slice(&minimal(&fan, &[0], no_indices(6)), "fan").unwrap();
    assert_eq!(scene.meshes[0].indices, vec![[1, 2, 0], [2, 3, 0]]);
    for mode in [0, 1, 2, 3] {
        let (scene, report) =
            load_slice_with_report(&minimal(&TRI, &[0], no_indices(mode)), "points").unwrap();
        assert!(scene.meshes.is_empty());
        assert_eq!(report.skipped_primitives.len(), 1);
        assert!(
            report.skipped_primitives[0].contains("only triangles"),
            "{report:?}"
        );
    }
}

#[test]
fn volume_and_transmission_map_to_absorption() {
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["extensionsUsed"] = json!(["KHR_materials_volume", "KHR_materials_transmission"]);
        d["materials"][0]["pbrMetallicRoughness"] =
            json!({"baseColorFactor": [1.0, 1.0, 1.0, 0.8]});
        d["materials"][0]["extensions"] = json!({
            "KHR_materials_volume": {"attenuationColor": [0.5, 1.0, 0.0], "attenuationDistance": 2.0, "thicknessFactor": 0.3},
            "KHR_materials_transmission": {"transmissionFactor": 0.25}
        });
    });
    let scene = load_slice(&b, "volume").unwrap();
    let m = &scene.materials[0];
    // -ln(0.5) / 2, -ln(1) / 2 = 0, and colour 0 -> 1e4 / 2.
    let want = Vec3::new(std::f32::consts::LN_2 / 2.0, 0.0, 5000.0);
    // ln and a division in f32: an ulp of 0.35 (3e-8) each; 5000 must come
    // out exact (its ulp is 5e-4, far above 1e-6).
    assert!(
        (m.absorption - want).abs().max_element() < 1e-6,
        "{}",
        m.absorption
    );
    assert_eq!(m.thickness, 0.3);
    assert_eq!(m.alpha_mode, AlphaMode::Blend);
    // Two f32 roundings of 0.6: an ulp (6e-8) each; 1e-7 is under 2.
    assert!(
        (m.base_color.w - 0.8 * 0.75).abs() < 1e-7,
        "alpha times (1 - transmission)"
    );

    // Volume without a distance: infinite, no absorption.
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["materials"][0]["extensions"] =
            json!({"KHR_materials_volume": {"attenuationColor": [0.5, 0.5, 0.5]}});
    });
    let m = &load_slice(&b, "volume").unwrap().materials[0];
    assert_eq!(
        (m.absorption, m.alpha_mode),
        (Vec3::ZERO, AlphaMode::Opaque)
    );
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["materials"][0]["extensions"] =
            json!({"KHR_materials_volume": {"attenuationDistance": -1.0}});
    });
    expect_err(load_slice(&b, "volume"), "attenuationDistance -1");
}

#[test]
fn material_parameters() {
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["materials"][0] = json!({
            "name": "mat", "alphaMode": "MASK", "doubleSided": true, "emissiveFactor": [0.5, 0.25, 0.0],
            "pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1.0], "metallicFactor": 1.0, "roughnessFactor": 0.5},
            "extensions": {"KHR_materials_unlit": {}}
        });
    });
    let scene = load_slice(&b, "mat").unwrap();
    let m = &scene.materials[0];
    assert_eq!(m.alpha_mode, AlphaMode::Mask { cutoff: 0.5 });
    assert!(m.double_sided && m.unlit);
    assert_eq!(m.base_color, Vec4::new(0.2, 0.4, 0.6, 1.0));
    assert_eq!(m.emissive, Vec3::new(0.5, 0.25, 0.0));
    // shininess 2 / 0.5^4 - 2 = 30, ks = 1 for a metal, kd = 0.25.
    match m.illumination {
        oit::scene::Illumination::BlinnPhong {
            kd, ks, shininess, ..
        } => assert_eq!((kd, ks, shininess), (0.25, 1.0, 30.0)),
        other => panic!("{other:?}"),
    }
    // No material: a default one is appended.
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["meshes"][0]["primitives"][0]
            .as_object_mut()
            .unwrap()
            .remove("material");
    });
    let scene = load_slice(&b, "nomat").unwrap();
    assert_eq!(scene.materials.len(), 1);
    assert_eq!(scene.materials[0].alpha_mode, AlphaMode::Opaque);
}

fn png(width: u32, height: u32, rgba: &[u8]) -> Vec<u8> {
    let img = image::RgbaImage::from_raw(width, height, rgba.to_vec()).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn embedded_png_texture_is_decoded_to_linear() {
    // Top row: sRGB 188 (linear ~0.5) red, alpha 128; bottom row: white, alpha 255.
    let data = png(1, 2, &[188, 0, 0, 128, 255, 255, 255, 255]);
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["images"] =
            json!([{"name": "img", "uri": format!("data:image/png;base64,{}", base64(&data))}]);
        d["samplers"] = json!([{"wrapS": 33071, "wrapT": 33648}]);
        d["textures"] = json!([{"source": 0, "sampler": 0}]);
        d["materials"][0]["pbrMetallicRoughness"] =
            json!({"baseColorTexture": {"index": 0, "texCoord": 1}});
    });
    let (scene, report) = load_slice_with_report(&b, "png").unwrap();
    let t = &scene.textures[scene.materials[0].base_color_texture.unwrap()];
    assert_eq!((t.width, t.height, t.name.as_str()), (1, 2, "img"));
    assert_eq!(
        (t.wrap_u, t.wrap_v),
        (Wrap::ClampToEdge, Wrap::MirroredRepeat)
    );
    let top = t.texels[0];
    // sRGB 188/255 -> 0.502886 linear (f64); alpha stays 128/255. Bounds:
    // the decoder's f32 pow, a few ulps (1e-5 is ~170); alpha is one f32
    // division, under an ulp (1e-6 is ~17).
    assert!((top.x - 0.502_886).abs() < 1e-5 && top.y == 0.0, "{top}");
    assert!((top.w - 128.0 / 255.0).abs() < 1e-6, "{top}");
    assert_eq!(t.texels[1], Vec4::ONE);
    assert!(
        report.notes.iter().any(|n| n.contains("TEXCOORD_1")),
        "{report:?}"
    );

    // A broken PNG is an error naming material and texture.
    let mut broken = data.clone();
    broken.truncate(broken.len() / 2);
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["images"] = json!([{"uri": format!("data:image/png;base64,{}", base64(&broken))}]);
        d["textures"] = json!([{"source": 0}]);
        d["materials"][0]["pbrMetallicRoughness"] = json!({"baseColorTexture": {"index": 0}});
    });
    let msg = expect_err(load_slice(&b, "broken"), "failed to decode");
    assert!(msg.contains("material 'mat' / texture 0"), "{msg}");
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["images"] =
            json!([{"uri": format!("data:image/png;base64,{}", base64(b"GIF89a......"))}]);
        d["textures"] = json!([{"source": 0}]);
        d["materials"][0]["pbrMetallicRoughness"] = json!({"baseColorTexture": {"index": 0}});
    });
    expect_err(load_slice(&b, "gif"), "PNG");
}

#[test]
fn external_files_resolve_relative_to_the_gltf() {
    // A .gltf beside its .bin, in a fresh folder under the target directory.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf-external");
    std::fs::create_dir_all(&dir).unwrap();
    let b = minimal(&TRI, &[0, 1, 2], |_| {});
    let mut doc: Value = serde_json::from_slice(&b).unwrap();
    // The same bytes `minimal` embedded: positions, then u32 indices.
    let mut bin: Vec<u8> = TRI.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
    bin.extend([0u32, 1, 2].iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(dir.join("tri data.bin"), &bin).unwrap();
    doc["buffers"][0]["uri"] = json!("tri%20data.bin");
    let path = dir.join("tri.gltf");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let scene = load(&path).unwrap();
    assert_eq!(scene.name, "tri.gltf");
    assert_eq!(scene.meshes[0].positions[1], Vec3::X);
    // A missing file names the URI.
    doc["buffers"][0]["uri"] = json!("nowhere.bin");
    std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
    let msg = expect_err(load(&path), "nowhere.bin");
    assert!(msg.contains("buffer 0"), "{msg}");
}

#[test]
fn malformed_base64_names_its_buffer_or_image() {
    // A stray symbol, and a dangling sixth of a byte, in a buffer's data URI.
    for payload in ["AAAA*AAA", "AAAAA"] {
        let b = minimal(&TRI, &[0, 1, 2], |d| {
            d["buffers"][0]["uri"] =
                json!(format!("data:application/octet-stream;base64,{payload}"))
        });
        let msg = expect_err(load_slice(&b, "b64"), "invalid base64 in data URI");
        assert!(msg.contains(": buffer 0: "), "{msg}");
    }
    // The same in an image's: the error names material, texture and image.
    let b = minimal(&TRI, &[0, 1, 2], |d| {
        d["images"] = json!([{"uri": "data:image/png;base64,iVBORw0K$$$$"}]);
        d["textures"] = json!([{"source": 0}]);
        d["materials"][0]["pbrMetallicRoughness"] = json!({"baseColorTexture": {"index": 0}});
    });
    let msg = expect_err(load_slice(&b, "b64"), "invalid base64 in data URI");
    assert!(
        msg.contains("material 'mat' / texture 0 / image 0"),
        "{msg}"
    );
}

#[test]
fn bad_percent_escapes_name_their_buffer() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("gltf-percent");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("tri.gltf");
    let mut doc: Value = serde_json::from_slice(&minimal(&TRI, &[0, 1, 2], |_| {})).unwrap();
    for (uri, needle) in [
        (
            "tri%2.bin",
            "'%' at byte 3 is not followed by two hex digits",
        ),
        (
            "tri%zz.bin",
            "'%' at byte 3 is not followed by two hex digits",
        ),
        ("tri%", "'%' at byte 3 is not followed by two hex digits"),
        ("tri%FF.bin", "do not decode to UTF-8"),
    ] {
        doc["buffers"][0]["uri"] = json!(uri);
        std::fs::write(&path, serde_json::to_vec(&doc).unwrap()).unwrap();
        let msg = expect_err(load(&path), needle);
        assert!(
            msg.contains(&format!(
                ": buffer 0: URI '{uri}' has invalid percent-escapes"
            )),
            "{msg}"
        );
    }
}

/// Appends `bytes` as a new base64 buffer with one view over it; returns the view index.
fn push_view(d: &mut Value, bytes: &[u8]) -> usize {
    let buffers = d["buffers"].as_array_mut().unwrap();
    buffers.push(json!({"byteLength": bytes.len(), "uri": format!("data:application/octet-stream;base64,{}", base64(bytes))}));
    let b = buffers.len() - 1;
    let views = d["bufferViews"].as_array_mut().unwrap();
    views.push(json!({"buffer": b, "byteLength": bytes.len()}));
    views.len() - 1
}

#[test]
fn sparse_accessor_overrides_elements() {
    let sparse = |index: u32| {
        move |d: &mut Value| {
            let iv = push_view(d, &index.to_le_bytes());
            let vv = push_view(d, &[0.0f32, 2.0, 0.0].map(f32::to_le_bytes).concat());
            d["accessors"][0]["sparse"] = json!({"count": 1, "indices": {"bufferView": iv, "componentType": 5125}, "values": {"bufferView": vv}});
        }
    };
    let scene = load_slice(&minimal(&TRI, &[0, 1, 2], sparse(2)), "sparse").unwrap();
    assert_eq!(
        scene.meshes[0].positions,
        vec![Vec3::ZERO, Vec3::X, Vec3::new(0.0, 2.0, 0.0)]
    );
    expect_err(
        load_slice(&minimal(&TRI, &[0, 1, 2], sparse(3)), "sparse"),
        "index 3 out of range",
    );
}

#[test]
fn corrupted_duck_binary_chunk_never_panics() {
    // Single-byte changes spread over the binary chunk (indices, positions,
    // normals, texture coordinates and the PNG): each loads or fails cleanly.
    let bytes = std::fs::read(DUCK).unwrap();
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let mut failures = 0;
    for i in (20 + json_len + 8..bytes.len()).step_by(1499) {
        let mut b = bytes.clone();
        b[i] ^= 0xA5;
        failures += load_slice(&b, "flip").is_err() as usize;
    }
    // Flips in the indices (the first view) push indices out of range.
    assert!(failures > 0);
}

/// A sampler's minification filter decides whether a mip chain is built:
/// absent and `*_MIPMAP_*` filters get one (sampled trilinearly), `NEAREST`
/// and `LINEAR` sample the base level only.
#[test]
fn min_filter_decides_the_mip_chain() {
    let data = png(4, 2, &[255; 4 * 2 * 4]);
    let uri = format!("data:image/png;base64,{}", base64(&data));
    for (sampler, levels) in [
        (None, 3),
        (Some(json!({})), 3),
        (Some(json!({"minFilter": 9987})), 3),
        (Some(json!({"minFilter": 9984})), 3),
        (Some(json!({"minFilter": 9728})), 1),
        (Some(json!({"minFilter": 9729})), 1),
    ] {
        let b = minimal(&TRI, &[0, 1, 2], |d| {
            d["images"] = json!([{ "uri": uri }]);
            match &sampler {
                Some(s) => {
                    d["samplers"] = json!([s]);
                    d["textures"] = json!([{"source": 0, "sampler": 0}]);
                }
                None => d["textures"] = json!([{"source": 0}]),
            }
            d["materials"][0]["pbrMetallicRoughness"] = json!({"baseColorTexture": {"index": 0}});
        });
        let scene = load_slice(&b, "filter").unwrap();
        let t = &scene.textures[0];
        assert_eq!(t.level_count(), levels, "{sampler:?}");
        // 4x2 -> 2x1 -> 1x1, white throughout.
        if levels == 3 {
            assert_eq!((t.mips[0].width, t.mips[0].height), (2, 1));
            assert!(t
                .mips
                .iter()
                .all(|l| l.texels.iter().all(|&c| c == Vec4::ONE)));
        }
    }
}
