//! glTF binary export: the container and document read back, the animation evaluated here
//! against kinanim's forward kinematics, the Khronos validator, and a Blender import.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use kinanim_export::gltf::{to_glb, GlbOptions, GltfError, Layout};
use kinanim_export::Character;
use serde_json::Value;

// ---------------------------------------------------------------------------------------------
// A small GLB reader.

struct Glb {
    json: Value,
    bin: Vec<u8>,
}

fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
}

/// Parses a GLB, checking the container: header, chunk types, lengths and padding.
fn parse(bytes: &[u8]) -> Glb {
    assert_eq!(&bytes[0..4], b"glTF");
    assert_eq!(u32_at(bytes, 4), 2, "version");
    assert_eq!(u32_at(bytes, 8) as usize, bytes.len(), "total length");
    let json_len = u32_at(bytes, 12) as usize;
    assert_eq!(&bytes[16..20], b"JSON");
    assert_eq!(json_len % 4, 0, "JSON chunk padded to 4 bytes");
    let json_bytes = &bytes[20..20 + json_len];
    let text = std::str::from_utf8(json_bytes).unwrap();
    assert!(json_len - text.trim_end_matches(' ').len() < 4, "JSON padded with at most 3 spaces");
    let json: Value = serde_json::from_str(text.trim_end()).unwrap();
    let at = 20 + json_len;
    let bin_len = u32_at(bytes, at) as usize;
    assert_eq!(&bytes[at + 4..at + 8], b"BIN\0");
    assert_eq!(bin_len % 4, 0, "BIN chunk padded to 4 bytes");
    assert_eq!(at + 8 + bin_len, bytes.len(), "nothing after the BIN chunk");
    let bin = bytes[at + 8..].to_vec();
    assert_eq!(json["buffers"].as_array().unwrap().len(), 1);
    assert_eq!(json["buffers"][0]["byteLength"].as_u64().unwrap() as usize, bin.len(), "buffer length");
    Glb { json, bin }
}

impl Glb {
    fn list(&self, key: &str) -> Vec<Value> {
        self.json[key].as_array().cloned().unwrap_or_default()
    }

    fn node_names(&self) -> Vec<String> {
        self.list("nodes").iter().map(|n| n["name"].as_str().unwrap_or("").to_string()).collect()
    }

    fn node(&self, name: &str) -> usize {
        self.node_names().iter().position(|n| n == name).unwrap_or_else(|| panic!("no node `{name}`"))
    }

    /// The bytes of accessor `i` (tightly packed, as written here) and its count, component
    /// type and width.
    fn accessor_bytes(&self, i: usize) -> (&[u8], usize, u64, usize) {
        let a = &self.json["accessors"][i];
        let view = &self.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        assert!(view.get("byteStride").is_none());
        let offset = view["byteOffset"].as_u64().unwrap_or(0) + a["byteOffset"].as_u64().unwrap_or(0);
        let width = match a["type"].as_str().unwrap() {
            "SCALAR" => 1,
            "VEC2" => 2,
            "VEC3" => 3,
            "VEC4" => 4,
            "MAT4" => 16,
            t => panic!("type {t}"),
        };
        let count = a["count"].as_u64().unwrap() as usize;
        let component = a["componentType"].as_u64().unwrap();
        let size = match component {
            5121 => 1,
            5123 => 2,
            5125 | 5126 => 4,
            c => panic!("component type {c}"),
        };
        let offset = offset as usize;
        assert_eq!(offset % size, 0, "aligned accessor");
        let len = count * width * size;
        assert!(len <= view["byteLength"].as_u64().unwrap() as usize);
        (&self.bin[offset..offset + len], count, component, width)
    }

    fn floats(&self, i: usize) -> Vec<Vec<f32>> {
        let (bytes, _, component, width) = self.accessor_bytes(i);
        assert_eq!(component, 5126);
        let values: Vec<f32> = bytes.chunks(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
        values.chunks(width).map(|c| c.to_vec()).collect()
    }

    fn uints(&self, i: usize) -> Vec<Vec<u32>> {
        let (bytes, _, component, width) = self.accessor_bytes(i);
        let values: Vec<u32> = match component {
            5121 => bytes.iter().map(|b| u32::from(*b)).collect(),
            5123 => bytes.chunks(2).map(|c| u32::from(u16::from_le_bytes(c.try_into().unwrap()))).collect(),
            5125 => bytes.chunks(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect(),
            c => panic!("component type {c}"),
        };
        values.chunks(width).map(|c| c.to_vec()).collect()
    }

    fn animation_index(&self, name: &str) -> usize {
        self.list("animations").iter().position(|a| a["name"] == name).unwrap_or_else(|| panic!("no animation {name}"))
    }
}

// ---------------------------------------------------------------------------------------------
// A small glTF evaluator: node TRS with an animation's keys, to world matrices.

type Mat = [[f64; 4]; 4];

fn mat_mul(a: &Mat, b: &Mat) -> Mat {
    let mut m = [[0.0; 4]; 4];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[r][k] * b[k][c]).sum();
        }
    }
    m
}

/// The matrix T·R·S (row-major, column vectors).
fn trs(t: [f64; 3], q: [f64; 4], s: [f64; 3]) -> Mat {
    let [x, y, z, w] = q;
    let r = [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ];
    let mut m = [[0.0; 4]; 4];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = r[i][j] * s[j];
        }
        m[i][3] = t[i];
    }
    m[3][3] = 1.0;
    m
}

fn vec_of(v: &Value, default: &[f64]) -> Vec<f64> {
    v.as_array().map(|a| a.iter().map(|x| x.as_f64().unwrap()).collect()).unwrap_or_else(|| default.to_vec())
}

/// Every node's world matrix at key `frame` of animation `animation` (static TRS where a
/// property is not animated, and everywhere for `None`).
fn world_matrices(g: &Glb, animation: Option<usize>, frame: usize) -> Vec<Mat> {
    let nodes = g.list("nodes");
    let mut local: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = nodes
        .iter()
        .map(|n| {
            assert!(n.get("matrix").is_none());
            (
                vec_of(&n["translation"], &[0.0; 3]),
                vec_of(&n["rotation"], &[0.0, 0.0, 0.0, 1.0]),
                vec_of(&n["scale"], &[1.0; 3]),
            )
        })
        .collect();
    if let Some(a) = animation {
        let anim = &g.json["animations"][a];
        for ch in anim["channels"].as_array().unwrap() {
            let sampler = &anim["samplers"][ch["sampler"].as_u64().unwrap() as usize];
            assert_eq!(sampler["interpolation"], "LINEAR");
            let out = g.floats(sampler["output"].as_u64().unwrap() as usize);
            let key: Vec<f64> = out[frame.min(out.len() - 1)].iter().map(|v| f64::from(*v)).collect();
            let node = ch["target"]["node"].as_u64().unwrap() as usize;
            match ch["target"]["path"].as_str().unwrap() {
                "translation" => local[node].0 = key,
                "rotation" => local[node].1 = key,
                "scale" => local[node].2 = key,
                p => panic!("path {p}"),
            }
        }
    }
    let mut parent = vec![None; nodes.len()];
    for (i, n) in nodes.iter().enumerate() {
        for c in n["children"].as_array().into_iter().flatten() {
            parent[c.as_u64().unwrap() as usize] = Some(i);
        }
    }
    let m = |l: &(Vec<f64>, Vec<f64>, Vec<f64>)| {
        trs([l.0[0], l.0[1], l.0[2]], [l.1[0], l.1[1], l.1[2], l.1[3]], [l.2[0], l.2[1], l.2[2]])
    };
    (0..nodes.len())
        .map(|i| {
            let mut world = m(&local[i]);
            let mut p = parent[i];
            while let Some(k) = p {
                world = mat_mul(&m(&local[k]), &world);
                p = parent[k];
            }
            world
        })
        .collect()
}

fn translation(m: &Mat) -> [f64; 3] {
    [m[0][3], m[1][3], m[2][3]]
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

// ---------------------------------------------------------------------------------------------
// Inputs and outputs.

fn characters(n: usize) -> Vec<Character> {
    (0..n).map(|k| common::noiseless_character(k).0).collect()
}

fn options(layout: Layout, markers: bool, target: bool) -> GlbOptions {
    GlbOptions { layout, markers, target: target.then(kinanim_ball::Target::default), ..Default::default() }
}

fn out_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("kinanim-gltf");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(name: &str, bytes: &[u8]) -> PathBuf {
    let path = out_dir().join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// Joint `j` of character `c` at frame `i`: its name prefix in the file.
fn joint_names(c: &Character, prefix: &str) -> Vec<String> {
    c.skeleton.joints.iter().map(|j| format!("{prefix}{}", j.name)).collect()
}

// ---------------------------------------------------------------------------------------------

#[test]
fn glb_container_and_document_structure() {
    let (c, _) = common::noiseless_character(0);
    let bytes = to_glb(std::slice::from_ref(&c), &options(Layout::Clips, true, true)).unwrap();
    let g = parse(&bytes);
    assert_eq!(g.json["asset"]["version"], "2.0");
    assert_eq!(g.json["asset"]["generator"], "kinanim");
    assert_eq!(g.json["asset"]["extras"]["units"], "metres");
    assert_eq!(g.json["asset"]["extras"]["up"], "+Y");

    let names = g.node_names();
    let mut expected: Vec<String> = joint_names(&c, "");
    expected.extend(["arm5", "ball"].map(String::from));
    expected.extend(c.markers_m.iter().map(|(m, _)| format!("marker_{m}")));
    expected.push("target".into());
    let mut sorted = names.clone();
    sorted.sort();
    expected.sort();
    assert_eq!(sorted, expected);

    // The joint chain: each joint the only child of the one before; rest TRS.
    let joints: Vec<usize> = joint_names(&c, "").iter().map(|n| g.node(n)).collect();
    for w in joints.windows(2) {
        assert_eq!(g.json["nodes"][w[0]]["children"], serde_json::json!([w[1]]));
    }
    assert!(g.json["nodes"][*joints.last().unwrap()].get("children").is_none());
    for (k, &j) in joints.iter().enumerate() {
        let node = &g.json["nodes"][j];
        assert!(node.get("rotation").is_none(), "identity rotation at rest");
        let t = vec_of(&node["translation"], &[0.0; 3]);
        let expect = if k == 0 { c.skeleton.rest_root_m } else { c.skeleton.joints[k].rest_offset_m };
        for a in 0..3 {
            assert_eq!(t[a] as f32, expect[a] as f32);
        }
    }

    // The skin: every joint, in chain order, with one inverse bind matrix each.
    let skins = g.list("skins");
    assert_eq!(skins.len(), 1);
    let skin_joints: Vec<usize> =
        skins[0]["joints"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
    assert_eq!(skin_joints, joints);
    let ibm = g.floats(skins[0]["inverseBindMatrices"].as_u64().unwrap() as usize);
    assert_eq!(ibm.len(), 5);
    // The skinned mesh node: a root of the scene, no transform.
    let arm = &g.json["nodes"][g.node("arm5")];
    assert_eq!(arm["skin"], 0);
    assert!(arm.get("translation").is_none() && arm.get("rotation").is_none() && arm.get("matrix").is_none());
    let roots: Vec<u64> =
        g.json["scenes"][0]["nodes"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert!(roots.contains(&(g.node("arm5") as u64)));
    assert!(roots.contains(&(joints[0] as u64)));

    // One clip named after the trial: root translation, 4 rotations, the ball, 5 markers.
    let animations = g.list("animations");
    assert_eq!(animations.len(), 1);
    assert_eq!(animations[0]["name"], c.name.as_str());
    assert_eq!(animations[0]["samplers"].as_array().unwrap().len(), 1 + 4 + 1 + 5);
    assert_eq!(animations[0]["channels"].as_array().unwrap().len(), 1 + 4 + 1 + 5);
    let n = c.motion.n_frames();
    for s in animations[0]["samplers"].as_array().unwrap() {
        let input = s["input"].as_u64().unwrap() as usize;
        let times = g.floats(input);
        assert_eq!(times.len(), n);
        for (i, t) in times.iter().enumerate() {
            assert_eq!(t[0], (i as f64 / c.motion.sample_rate_hz) as f32, "frame time {i}");
        }
        let a = &g.json["accessors"][input];
        assert_eq!(a["min"][0].as_f64().unwrap(), 0.0);
        assert_eq!(a["max"][0].as_f64().unwrap() as f32, times[n - 1][0]);
        assert_eq!(g.floats(s["output"].as_u64().unwrap() as usize).len(), n);
    }
    let rotations =
        animations[0]["channels"].as_array().unwrap().iter().filter(|c| c["target"]["path"] == "rotation").count();
    assert_eq!(rotations, 4, "no rotation on the end joint");

    // Materials: skin, ball, target, markers; the flat target double-sided.
    let materials = g.list("materials");
    let mut material_names: Vec<&str> = materials.iter().map(|m| m["name"].as_str().unwrap()).collect();
    material_names.sort();
    assert_eq!(material_names, ["ball", "marker", "skin", "target"]);
    let target = materials.iter().find(|m| m["name"] == "target").unwrap();
    assert_eq!(target["doubleSided"], true);
}

#[test]
fn glb_names_per_layout() {
    let cs = characters(3);
    let clips = parse(&to_glb(&cs, &options(Layout::Clips, false, false)).unwrap());
    assert_eq!(clips.list("skins").len(), 1);
    assert!(clips.node_names().contains(&"hip".to_string()));
    let clip_names: Vec<String> =
        clips.list("animations").iter().map(|a| a["name"].as_str().unwrap().to_string()).collect();
    assert_eq!(clip_names, ["trial_001", "trial_002", "trial_003"]);

    let overlay = parse(&to_glb(&cs, &options(Layout::Overlay, false, false)).unwrap());
    assert_eq!(overlay.list("skins").len(), 3);
    assert_eq!(overlay.list("animations").len(), 1);
    for c in &cs {
        for n in joint_names(c, &format!("{}/", c.name)) {
            overlay.node(&n);
        }
        overlay.node(&format!("{}/ball", c.name));
        overlay.node(&format!("{}/arm5", c.name));
    }
    // Regression: an overlay imported in Blender as one armature with one material. Each trial
    // has a root node of its own over its joints, and a material in its trial colour.
    let mut materials = std::collections::HashSet::new();
    for c in &cs {
        let root = &overlay.json["nodes"][overlay.node(&c.name)];
        let children: Vec<usize> =
            root["children"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
        assert!(children.contains(&overlay.node(&format!("{}/hip", c.name))), "{}", c.name);
        let mesh = overlay.json["nodes"][overlay.node(&format!("{}/arm5", c.name))]["mesh"].as_u64().unwrap() as usize;
        let material = overlay.json["meshes"][mesh]["primitives"][0]["material"].as_u64().unwrap();
        let colour =
            overlay.json["materials"][material as usize]["pbrMetallicRoughness"]["baseColorFactor"].to_string();
        materials.insert(colour);
    }
    assert_eq!(materials.len(), cs.len(), "one colour per trial");
    // Regression: glTF has no frame rate; the file says it.
    assert_eq!(overlay.json["asset"]["extras"]["sample_rate_hz"], 30.0);

    let lanes = parse(&to_glb(&cs, &options(Layout::SideBySide, true, true)).unwrap());
    for (k, c) in cs.iter().enumerate() {
        let lane = &lanes.json["nodes"][lanes.node(&format!("{}/lane", c.name))];
        let t: Vec<f32> = vec_of(&lane["translation"], &[0.0; 3]).iter().map(|v| *v as f32).collect();
        assert_eq!(t, [0.0, 0.0, (k as f64 * 0.8) as f32]);
        let children: Vec<usize> =
            lane["children"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap() as usize).collect();
        assert!(children.contains(&lanes.node(&format!("{}/hip", c.name))));
        assert!(children.contains(&lanes.node(&format!("{}/ball", c.name))));
        assert!(children.contains(&lanes.node(&format!("{}/marker_finger", c.name))));
        assert!(!children.contains(&lanes.node(&format!("{}/arm5", c.name))), "the skinned mesh stays a root");
    }
}

#[test]
fn glb_bytes_are_deterministic() {
    let cs = characters(2);
    for layout in [Layout::Clips, Layout::Overlay, Layout::SideBySide] {
        let o = options(layout, true, true);
        assert_eq!(to_glb(&cs, &o).unwrap(), to_glb(&cs, &o).unwrap(), "{layout:?}");
    }
}

/// Every joint node's world position at every frame, evaluated from the file, against
/// kinanim's forward kinematics (plus the lane offset side by side).
#[test]
fn joint_nodes_follow_forward_kinematics_in_every_layout() {
    let cs = characters(3);
    let tol = 1e-6;
    let mut worst: f64 = 0.0;
    let mut check = |g: &Glb, animation: usize, names: &[String], expected: &[Vec<[f64; 3]>], offset: [f64; 3]| {
        let nodes: Vec<usize> = names.iter().map(|n| g.node(n)).collect();
        for (i, frame) in expected.iter().enumerate() {
            let world = world_matrices(g, Some(animation), i);
            for (j, &node) in nodes.iter().enumerate() {
                let e = [frame[j][0] + offset[0], frame[j][1] + offset[1], frame[j][2] + offset[2]];
                let d = dist(translation(&world[node]), e);
                worst = worst.max(d);
                assert!(d < tol, "{}: frame {i}: {d} m", names[j]);
            }
        }
    };

    // One character.
    let single = parse(&to_glb(&cs[..1], &options(Layout::Clips, false, false)).unwrap());
    check(&single, 0, &joint_names(&cs[0], ""), &common::forward_kinematics(&cs[0]), [0.0; 3]);

    // Clips: clip k on skeleton 0 puts every segment along character k's, with skeleton 0's
    // lengths, from character k's root.
    let clips = parse(&to_glb(&cs, &options(Layout::Clips, false, false)).unwrap());
    let lengths: Vec<f64> =
        cs[0].skeleton.joints[1..].iter().map(|j| j.rest_offset_m[0].hypot(j.rest_offset_m[1])).collect();
    for c in &cs {
        let fk = common::forward_kinematics(c);
        let retargeted: Vec<Vec<[f64; 3]>> = fk
            .iter()
            .map(|frame| {
                let mut p = frame[0];
                let mut out = vec![p];
                for (s, l) in lengths.iter().enumerate() {
                    let (dx, dy) = (frame[s + 1][0] - frame[s][0], frame[s + 1][1] - frame[s][1]);
                    let n = dx.hypot(dy);
                    p = [p[0] + l * dx / n, p[1] + l * dy / n, p[2]];
                    out.push(p);
                }
                out
            })
            .collect();
        check(&clips, clips.animation_index(&c.name), &joint_names(&cs[0], ""), &retargeted, [0.0; 3]);
    }

    // Overlay and side by side: every character's own skeleton.
    for layout in [Layout::Overlay, Layout::SideBySide] {
        let g = parse(&to_glb(&cs, &options(layout, true, true)).unwrap());
        for (k, c) in cs.iter().enumerate() {
            let z = if layout == Layout::SideBySide { (k as f64 * 0.8) as f32 as f64 } else { 0.0 };
            check(&g, 0, &joint_names(c, &format!("{}/", c.name)), &common::forward_kinematics(c), [0.0, 0.0, z]);
        }
    }
    eprintln!("joint nodes vs forward kinematics: max error {worst:.2e} m");
}

/// Clips drive skeleton 0: a character whose rest pose differs (same motion, another rest
/// direction of the upper arm) still puts every joint where its own forward kinematics does.
#[test]
fn clips_retarget_a_different_rest_pose_onto_the_first_skeleton() {
    let (c0, _) = common::noiseless_character(0);
    let mut c1 = c0.clone();
    c1.name = "turned".into();
    let delta: f64 = 0.4;
    let o = c1.skeleton.joints[2].rest_offset_m;
    let (s, co) = delta.sin_cos();
    c1.skeleton.joints[2].rest_offset_m = [co * o[0] - s * o[1], s * o[0] + co * o[1], o[2]];
    c1.motion.rotation_rad[1].iter_mut().for_each(|r| *r -= delta);
    c1.motion.rotation_rad[2].iter_mut().for_each(|r| *r += delta);
    let fk1 = common::forward_kinematics(&c1);
    let fk0 = common::forward_kinematics(&c0);
    assert!(fk1.iter().flatten().zip(fk0.iter().flatten()).all(|(a, b)| dist(*a, *b) < 1e-9), "same motion");

    let g = parse(&to_glb(&[c0.clone(), c1.clone()], &options(Layout::Clips, false, false)).unwrap());
    let nodes: Vec<usize> = joint_names(&c0, "").iter().map(|n| g.node(n)).collect();
    let clip = g.animation_index("turned");
    for (i, frame) in fk1.iter().enumerate() {
        let world = world_matrices(&g, Some(clip), i);
        for (j, &node) in nodes.iter().enumerate() {
            let d = dist(translation(&world[node]), frame[j]);
            assert!(d < 1e-6, "joint {j}, frame {i}: {d} m");
        }
    }
}

#[test]
fn ball_and_marker_nodes_follow_their_tracks() {
    let (mut c, _) = common::noiseless_character(0);
    // Missing marker samples hold the last value.
    let elbow = c.markers_m.iter().position(|(m, _)| m == "elbow").unwrap();
    for i in 10..15 {
        c.markers_m[elbow].1[i] = [f64::NAN; 3];
    }
    let g = parse(&to_glb(std::slice::from_ref(&c), &options(Layout::Clips, true, false)).unwrap());
    let ball = g.node("ball");
    let track = c.ball_m.as_ref().unwrap();
    for (i, p) in track.iter().enumerate() {
        let world = world_matrices(&g, Some(0), i);
        assert!(dist(translation(&world[ball]), *p) < 1e-6, "ball, frame {i}");
        for (m, t) in &c.markers_m {
            let expected = if m == "elbow" && (10..15).contains(&i) { t[9] } else { t[i] };
            let node = g.node(&format!("marker_{m}"));
            assert!(dist(translation(&world[node]), expected) < 1e-6, "marker {m}, frame {i}");
        }
    }
}

/// The arm mesh: valid attributes, and skinned at every frame it stays around the posed chain.
#[test]
fn skinned_arm_mesh_is_well_formed_and_follows_the_bones() {
    let (c, _) = common::noiseless_character(0);
    let g = parse(&to_glb(std::slice::from_ref(&c), &options(Layout::Clips, false, false)).unwrap());
    let mesh = &g.json["meshes"][g.json["nodes"][g.node("arm5")]["mesh"].as_u64().unwrap() as usize];
    let prim = &mesh["primitives"][0];
    let attr = |name: &str| prim["attributes"][name].as_u64().unwrap() as usize;
    let positions = g.floats(attr("POSITION"));
    let normals = g.floats(attr("NORMAL"));
    let joints = g.uints(attr("JOINTS_0"));
    let weights = g.floats(attr("WEIGHTS_0"));
    let indices = g.uints(prim["indices"].as_u64().unwrap() as usize);
    let n = positions.len();
    assert!(n > 100);
    assert_eq!((normals.len(), joints.len(), weights.len()), (n, n, n));
    assert_eq!(indices.len() % 3, 0);
    assert!(indices.iter().all(|i| (i[0] as usize) < n));

    // POSITION min/max are the data's.
    let a = &g.json["accessors"][attr("POSITION")];
    for k in 0..3 {
        let lo = positions.iter().map(|p| p[k]).fold(f32::INFINITY, f32::min);
        let hi = positions.iter().map(|p| p[k]).fold(f32::NEG_INFINITY, f32::max);
        assert_eq!(a["min"][k].as_f64().unwrap() as f32, lo);
        assert_eq!(a["max"][k].as_f64().unwrap() as f32, hi);
    }
    for (v, nrm) in normals.iter().enumerate() {
        let l = nrm.iter().map(|x| f64::from(*x).powi(2)).sum::<f64>().sqrt();
        assert!((l - 1.0).abs() < 1e-6, "normal {v}: |n| = {l}");
    }
    let mut blended = 0;
    for (v, (j, w)) in joints.iter().zip(&weights).enumerate() {
        let sum: f32 = w.iter().sum();
        assert!((sum - 1.0).abs() < 1e-6, "vertex {v}: weights sum to {sum}");
        assert!(w.iter().all(|x| *x >= 0.0));
        let used: Vec<u32> = (0..4).filter(|&s| w[s] > 0.0).map(|s| j[s]).collect();
        let mut distinct = used.clone();
        distinct.dedup();
        assert_eq!(used.len(), distinct.len(), "vertex {v}: duplicate joints {j:?}");
        assert!((0..4).all(|s| w[s] > 0.0 || j[s] == 0), "vertex {v}: an unused slot names a joint");
        assert!(j.iter().all(|x| *x < 5));
        if used.len() > 1 {
            blended += 1;
        }
    }
    assert!(blended > 0, "some vertices blend across joints");

    // Outward: every triangle wound counterclockwise seen from outside (its face normal along
    // its vertices' normals), the closed surface's signed volume positive, and every normal
    // pointing away from some segment's axis it is near.
    let f = |p: &[f32]| [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])];
    let mut volume = 0.0;
    for t in indices.chunks(3) {
        let [a, b, c] =
            [f(&positions[t[0][0] as usize]), f(&positions[t[1][0] as usize]), f(&positions[t[2][0] as usize])];
        let (u, v) = ([b[0] - a[0], b[1] - a[1], b[2] - a[2]], [c[0] - a[0], c[1] - a[1], c[2] - a[2]]);
        let face = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
        let along: f64 =
            t.iter().map(|i| (0..3).map(|k| face[k] * f64::from(normals[i[0] as usize][k])).sum::<f64>()).sum();
        assert!(along > 0.0, "triangle {t:?} wound against its normals");
        volume += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
            + a[2] * (b[0] * c[1] - b[1] * c[0]))
            / 6.0;
    }
    assert!(volume > 0.0, "signed volume {volume}");
    let rest = world_matrices(&g, None, 0);
    let joint_nodes: Vec<usize> = joint_names(&c, "").iter().map(|n| g.node(n)).collect();
    let rest_joints: Vec<[f64; 3]> = joint_nodes.iter().map(|&j| translation(&rest[j])).collect();
    // The nearest point of each segment to p, and its distance.
    let segments = |p: [f64; 3], chain: &[[f64; 3]]| -> Vec<(f64, [f64; 3])> {
        chain
            .windows(2)
            .map(|s| {
                let ab = [s[1][0] - s[0][0], s[1][1] - s[0][1], s[1][2] - s[0][2]];
                let ap = [p[0] - s[0][0], p[1] - s[0][1], p[2] - s[0][2]];
                let t = ((ab[0] * ap[0] + ab[1] * ap[1] + ab[2] * ap[2])
                    / (ab[0].powi(2) + ab[1].powi(2) + ab[2].powi(2)))
                .clamp(0.0, 1.0);
                let q = [s[0][0] + t * ab[0], s[0][1] + t * ab[1], s[0][2] + t * ab[2]];
                (dist(p, q), q)
            })
            .collect()
    };
    let nearest =
        |p: [f64; 3], chain: &[[f64; 3]]| segments(p, chain).into_iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    for (v, p) in positions.iter().enumerate() {
        let p = f(p);
        let d = nearest(p, &rest_joints);
        // (In the planar rest pose the arm hangs along the trunk: capsules may overlap.)
        assert!(d < 0.0701, "vertex {v}: {d} m from the chain at rest");
        let outward = segments(p, &rest_joints).into_iter().any(|(d, q)| {
            d > 0.005 && d < 0.0701 && (0..3).map(|k| (p[k] - q[k]) * f64::from(normals[v][k])).sum::<f64>() > 0.0
        });
        assert!(outward, "vertex {v}: normal points inward");
    }
    // At rest the skin is the identity: joint world matrix × inverse bind matrix = I.
    let ibm = g.floats(g.json["skins"][0]["inverseBindMatrices"].as_u64().unwrap() as usize);
    for (k, &j) in joint_nodes.iter().enumerate() {
        let m = &ibm[k];
        let ibm_mat: Mat = std::array::from_fn(|r| std::array::from_fn(|col| f64::from(m[col * 4 + r])));
        let id = mat_mul(&rest[j], &ibm_mat);
        for (r, row) in id.iter().enumerate() {
            for (col, v) in row.iter().enumerate() {
                let e = if r == col { 1.0 } else { 0.0 };
                assert!((v - e).abs() < 1e-6, "joint {k}: G·IBM ≠ I");
            }
        }
    }
    // Posed: every skinned vertex stays within the largest radius of the posed chain.
    for i in (0..c.motion.n_frames()).step_by(3) {
        let world = world_matrices(&g, Some(0), i);
        let chain: Vec<[f64; 3]> = joint_nodes.iter().map(|&j| translation(&world[j])).collect();
        let skinning: Vec<Mat> = joint_nodes
            .iter()
            .enumerate()
            .map(|(k, &j)| {
                let m = &ibm[k];
                mat_mul(&world[j], &std::array::from_fn(|r| std::array::from_fn(|col| f64::from(m[col * 4 + r]))))
            })
            .collect();
        for (v, p) in positions.iter().enumerate() {
            let p = f(p);
            let mut s = [0.0; 3];
            for slot in 0..4 {
                let w = f64::from(weights[v][slot]);
                let m = &skinning[joints[v][slot] as usize];
                for r in 0..3 {
                    s[r] += w * (m[r][0] * p[0] + m[r][1] * p[1] + m[r][2] * p[2] + m[r][3]);
                }
            }
            let d = nearest(s, &chain);
            assert!(d < 0.0701, "frame {i} vertex {v}: {d} m from the posed chain");
        }
    }
}

#[test]
fn glb_rejects_what_it_cannot_write() {
    assert_eq!(to_glb(&[], &GlbOptions::default()), Err(GltfError::NoCharacters));
    let mut cs = characters(2);
    cs[1].skeleton.joints[2].name = "knee".into();
    assert!(matches!(
        to_glb(&cs, &options(Layout::Clips, false, false)),
        Err(GltfError::MismatchedSkeleton { ref character, .. }) if character == "trial_002"
    ));
    // Other layouts take different skeletons.
    assert!(to_glb(&cs, &options(Layout::Overlay, false, false)).is_ok());
    let mut c = cs[0].clone();
    c.motion.rotation_rad[1][3] = f64::NAN;
    assert!(matches!(to_glb(&[c], &GlbOptions::default()), Err(GltfError::NonFinite { .. })));
    let mut c = cs[0].clone();
    c.ball_m.as_mut().unwrap().pop();
    assert!(matches!(to_glb(&[c], &GlbOptions::default()), Err(GltfError::Length { .. })));
    let mut c = cs[0].clone();
    c.skeleton.joints[3].rest_offset_m = [0.0; 3];
    assert!(matches!(to_glb(&[c], &GlbOptions::default()), Err(GltfError::DegenerateSegment { .. })));
}

// ---------------------------------------------------------------------------------------------
// External tools.

fn js_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/js")
}

/// The Khronos glTF validator on every kind of file written here: no errors, no warnings.
#[test]
fn khronos_validator_finds_no_errors_or_warnings() {
    let test = "khronos_validator_finds_no_errors_or_warnings";
    let Some(node) = kinanim_testkit::tools::find_or_skip("node", test) else { return };
    let js = js_dir();
    if !js.join("node_modules/gltf-validator").is_dir() {
        kinanim_testkit::testdata::skip_or_fail(
            test,
            "tests/js/node_modules/gltf-validator is missing (npm install in tests/js)",
        );
        return;
    }
    let cs = characters(3);
    let mut floor = options(Layout::Clips, false, true);
    floor.target = Some(kinanim_ball::Target { x_m: 4.0, y_m: 0.0, plane: kinanim_ball::TargetPlane::Horizontal });
    let files = [
        write("single.glb", &to_glb(&cs[..1], &GlbOptions::default()).unwrap()),
        write("single_markers_target.glb", &to_glb(&cs[..1], &options(Layout::Clips, true, true)).unwrap()),
        write("single_floor_target.glb", &to_glb(&cs[..1], &floor).unwrap()),
        write("clips.glb", &to_glb(&cs, &options(Layout::Clips, true, true)).unwrap()),
        write("overlay.glb", &to_glb(&cs, &options(Layout::Overlay, true, true)).unwrap()),
        write("side_by_side.glb", &to_glb(&cs, &options(Layout::SideBySide, true, true)).unwrap()),
    ];
    let out = Command::new(node).arg(js.join("validate.mjs")).args(&files).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    eprintln!("{stdout}{}", String::from_utf8_lossy(&out.stderr));
    let counts: Vec<Value> = stdout
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|v| v.get("numErrors").is_some())
        .collect();
    assert_eq!(counts.len(), files.len(), "a report per file");
    for c in &counts {
        assert_eq!((c["numErrors"].as_u64(), c["numWarnings"].as_u64()), (Some(0), Some(0)), "{c}");
    }
    assert!(out.status.success(), "validator exit status {:?}", out.status);
}

/// Blender imports the .glb of a synthetic throw: every bone's head and the ball at every
/// frame where kinanim's forward kinematics and ball track put them (within 1 mm).
#[test]
fn blender_import_puts_bones_and_ball_on_the_tracks() {
    let test = "blender_import_puts_bones_and_ball_on_the_tracks";
    let Some(blender) = kinanim_testkit::tools::find_or_skip("blender", test) else { return };
    let (c, _) = common::noiseless_character(0);
    let glb =
        write("blender_trial.glb", &to_glb(std::slice::from_ref(&c), &options(Layout::Clips, true, true)).unwrap());
    let fk = common::forward_kinematics(&c);
    let bones: serde_json::Map<String, Value> = c
        .skeleton
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| (joint.name.clone(), serde_json::json!(fk.iter().map(|f| f[j]).collect::<Vec<_>>())))
        .collect();
    let mut objects = serde_json::Map::new();
    objects.insert("ball".into(), serde_json::json!(c.ball_m.as_ref().unwrap()));
    for (m, track) in &c.markers_m {
        objects.insert(format!("marker_{m}"), serde_json::json!(track));
    }
    let expected = serde_json::json!({
        "fps": c.motion.sample_rate_hz,
        "frames": c.motion.n_frames(),
        "tolerance_m": 1e-3,
        "bones": bones,
        "objects": objects,
    });
    let expected_path = write("blender_expected.json", expected.to_string().as_bytes());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/blender/check_glb.py");
    let out = Command::new(blender)
        .args(["-b", "--factory-startup", "--python-exit-code", "3", "--python"])
        .arg(&script)
        .arg("--")
        .arg(&glb)
        .arg(&expected_path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let report: Vec<&str> = stdout.lines().filter(|l| l.starts_with("check_glb")).collect();
    eprintln!("{}", report.join("\n"));
    assert!(out.status.success(), "blender exit {:?}\n{stdout}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    assert!(report.iter().any(|l| l.contains("OK")), "{stdout}");
}

/// Regression: `--layout overlay` imported in Blender as one armature with one material.
#[test]
fn blender_imports_an_overlay_as_one_armature_and_colour_per_trial() {
    let test = "blender_imports_an_overlay_as_one_armature_and_colour_per_trial";
    let Some(blender) = kinanim_testkit::tools::find_or_skip("blender", test) else { return };
    let cs = characters(3);
    let glb = write("blender_overlay.glb", &to_glb(&cs, &options(Layout::Overlay, false, false)).unwrap());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/blender/count_glb.py");
    let out = Command::new(blender)
        .args(["-b", "--factory-startup", "--python-exit-code", "3", "--python"])
        .arg(&script)
        .arg("--")
        .arg(&glb)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "blender exit {:?}\n{stdout}\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    let line = stdout.lines().find_map(|l| l.strip_prefix("count_glb ")).unwrap_or_else(|| panic!("{stdout}"));
    let r: Value = serde_json::from_str(line).unwrap();
    assert_eq!(r["armatures"], 3, "{r}");
    let skins: Vec<&str> = r["materials"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|m| m.as_str())
        .filter(|m| m.starts_with("skin"))
        .collect();
    assert_eq!(skins.len(), 3, "{r}");
}
