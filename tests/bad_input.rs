//! Bad input gets a clear error naming the file, the element and the value; nothing panics.

use std::path::{Path, PathBuf};

use cage::Error;
use cage::scene::{Scene, SceneOptions};

const ARM: &str = r#"<robot name="arm">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="l1"><collision><origin xyz="0 0 0.2"/><geometry><cylinder radius="0.03" length="0.4"/></geometry></collision></link>
  <link name="l2"><collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.03" length="0.3"/></geometry></collision></link>
  <link name="hand"><collision><geometry>MESH</geometry></collision></link>
  <link name="finger"><collision><origin xyz="0 0 0.03"/><geometry><box size="0.01 0.01 0.06"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.05"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="JTYPE"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4" rpy="ORIGIN"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="jh" type="fixed"><parent link="l2"/><child link="hand"/><origin xyz="0 0 0.3"/></joint>
  <joint name="jf" type="revolute"><parent link="hand"/><child link="finger"/><axis xyz="0 1 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

const DOOR: &str = r#"<robot name="door">
  <link name="frame"><collision><geometry><box size="0.1 0.1 2"/></geometry></collision></link>
  <link name="panel"><collision><origin xyz="0 0.45 1"/><geometry><box size="0.03 0.9 2"/></geometry></collision></link>
  <link name="knob"><collision><geometry><sphere radius="0.03"/></geometry></collision></link>
  <joint name="hinge" type="revolute"><parent link="frame"/><child link="panel"/><axis xyz="0 0 1"/><limit lower="0" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="kj" type="fixed"><parent link="panel"/><child link="knob"/><origin xyz="0.06 0.8 1"/></joint>
</robot>"#;

const SCENE: &str = r#"
[robot]
urdf = "arm.urdf"
base_link = "BASE"
tip_link = "hand"
preshape = { PRESHAPE = 0.5 }
base_pose = { xyz = [-0.5, 0.0, 0.0] }
HOME

[object]
urdf = "door.urdf"
joints = ["OBJJOINT"]
handle_link = "HANDLE"
pose = { xyz = [0.3, 0.0, 0.0] }

[task]
start = [START]
goal = [1.0]

[seed_grasp]
xyz = [0.1, 0.0, 0.0]
rpy = [0.0, ROLL, 0.0]
EXTRA
"#;

struct Case {
    dir: PathBuf,
}

impl Case {
    fn new(tag: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("cage-bad-{}-{tag}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Case { dir }
    }
    fn write(&self, name: &str, text: &str) -> PathBuf {
        let p = self.dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        std::fs::remove_dir_all(&self.dir).ok();
    }
}

#[derive(Clone)]
struct Edit {
    arm: String,
    door: String,
    scene: String,
}

impl Default for Edit {
    fn default() -> Self {
        let arm = ARM
            .replace("MESH", r#"<box size="0.05 0.05 0.05"/>"#)
            .replace("JTYPE", "revolute")
            .replace("ORIGIN", "0 0 0");
        let scene = SCENE
            .replace("BASE", "base")
            .replace("PRESHAPE", "jf")
            .replace("HOME", "")
            .replace("OBJJOINT", "hinge")
            .replace("HANDLE", "knob")
            .replace("START", "0.0")
            .replace("ROLL", "0.0")
            .replace("EXTRA", "");
        Edit {
            arm,
            door: DOOR.to_string(),
            scene,
        }
    }
}

fn load(tag: &str, e: &Edit) -> (Case, PathBuf, Result<Scene, Error>) {
    let c = Case::new(tag);
    c.write("arm.urdf", &e.arm);
    c.write("door.urdf", &e.door);
    let p = c.write("scene.toml", &e.scene);
    let r = Scene::load(&p, &SceneOptions::default());
    (c, p, r)
}

fn expect_err(tag: &str, e: Edit, must_contain: &[&str]) -> Error {
    let (_c, _p, r) = load(tag, &e);
    let err = match r {
        Ok(_) => panic!("{tag}: loaded although the input is bad"),
        Err(err) => err,
    };
    let msg = err.to_string();
    for m in must_contain {
        assert!(
            msg.contains(m),
            "{tag}: message `{msg}` does not mention `{m}`"
        );
    }
    err
}

fn scene_with(f: impl Fn(&str) -> String) -> Edit {
    let mut e = Edit::default();
    e.scene = f(&e.scene);
    e
}

fn arm_with(f: impl Fn(&str) -> String) -> Edit {
    let mut e = Edit::default();
    e.arm = f(&e.arm);
    e
}

#[test]
fn the_good_case_loads() {
    let (_c, _p, r) = load("good", &Edit::default());
    let s = r.unwrap();
    assert_eq!(s.robot.dof(), 2);
    assert_eq!(s.robot.tree.frozen, vec![("jf".to_string(), 0.5)]);
    // Too short for full-pose IK: the scene still loads; asking for IK says why not.
    let e = s.ik().unwrap_err().to_string();
    assert!(
        e.contains("2 planned joints") && e.contains("at least 6"),
        "{e}"
    );
}

#[test]
fn missing_and_malformed_files() {
    let e = expect_err(
        "missing-urdf",
        scene_with(|s| s.replace("urdf = \"arm.urdf\"", "urdf = \"nope.urdf\"")),
        &["nope.urdf", "[robot] urdf", "scene.toml", "no such file"],
    );
    assert!(matches!(e, Error::MissingFile { .. }));
    // The message names the folder the path was resolved against, so a scene copied away
    // from the models it points at says where it looked.
    let Error::MissingFile { folder, .. } = &e else {
        unreachable!()
    };
    assert!(
        e.to_string().contains(folder.as_str()) && folder.contains("missing-urdf"),
        "{e}"
    );
    let e = expect_err(
        "missing-object-urdf",
        scene_with(|s| s.replace("urdf = \"door.urdf\"", "urdf = \"../doors/door.urdf\"")),
        &["[object] urdf = `../doors/door.urdf`", "no such file"],
    );
    assert!(matches!(e, Error::MissingFile { .. }));
    expect_err(
        "missing-obstacle-urdf",
        scene_with(|s| {
            s.to_string() + "\n[[obstacles]]\nname = \"shelf\"\nurdf = \"shelf.urdf\"\n"
        }),
        &["obstacles[0] `shelf`.urdf = `shelf.urdf`", "no such file"],
    );
    let e = expect_err(
        "malformed-urdf",
        arm_with(|_| "<robot name=\"x\"><link name=".into()),
        &["arm.urdf", "malformed URDF"],
    );
    assert!(matches!(e, Error::Urdf { .. }));
    let e = expect_err(
        "malformed-toml",
        scene_with(|s| s.replace("[task]", "[task")),
        &["scene.toml", "malformed scene"],
    );
    assert!(matches!(e, Error::Scene { .. }));
    let err = Scene::load(
        Path::new("/nonexistent/scene.toml"),
        &SceneOptions::default(),
    )
    .unwrap_err();
    assert!(err.to_string().contains("/nonexistent/scene.toml"));
}

#[test]
fn unknown_scene_key_is_refused() {
    expect_err(
        "unknown-key",
        scene_with(|s| s.replace("[task]", "[task]\nstpe = 0.1")),
        &["stpe", "scene.toml"],
    );
    expect_err(
        "unknown-section",
        scene_with(|s| s.replace("EXTRA", "").to_string() + "\n[planer]\nx = 1\n"),
        &["planer"],
    );
}

#[test]
fn meshes_and_packages() {
    let e = expect_err(
        "missing-mesh",
        arm_with(|a| {
            a.replace(
                r#"<box size="0.05 0.05 0.05"/>"#,
                r#"<mesh filename="meshes/palm.stl"/>"#,
            )
        }),
        &["arm.urdf", "hand", "meshes/palm.stl", "does not exist"],
    );
    assert!(matches!(e, Error::Mesh { .. }));
    let e = expect_err(
        "package",
        arm_with(|a| {
            a.replace(
                r#"<box size="0.05 0.05 0.05"/>"#,
                r#"<mesh filename="package://nopkg/palm.stl"/>"#,
            )
        }),
        &["nopkg", "package://nopkg/palm.stl", "hand"],
    );
    assert!(matches!(e, Error::Package { .. }));
    // A file that is not a mesh.
    let c = Case::new("garbage-mesh");
    c.write("junk.stl", "this is not an stl file");
    let mut e = Edit::default();
    e.arm = e.arm.replace(
        r#"<box size="0.05 0.05 0.05"/>"#,
        r#"<mesh filename="junk.stl"/>"#,
    );
    c.write("arm.urdf", &e.arm);
    c.write("door.urdf", &e.door);
    let p = c.write("scene.toml", &e.scene);
    let err = Scene::load(&p, &SceneOptions::default()).unwrap_err();
    assert!(matches!(err, Error::Mesh { .. }), "{err}");
    assert!(err.to_string().contains("junk.stl"));
}

#[test]
fn unknown_names() {
    for (tag, edit, name) in [
        (
            "base",
            scene_with(|s| s.replace("base_link = \"base\"", "base_link = \"bsae\"")),
            "bsae",
        ),
        (
            "preshape",
            scene_with(|s| s.replace("preshape = { jf", "preshape = { jff")),
            "jff",
        ),
        (
            "objjoint",
            scene_with(|s| s.replace("joints = [\"hinge\"]", "joints = [\"hnige\"]")),
            "hnige",
        ),
        (
            "handle",
            scene_with(|s| s.replace("handle_link = \"knob\"", "handle_link = \"knbo\"")),
            "knbo",
        ),
    ] {
        let e = expect_err(tag, edit, &[name]);
        assert!(matches!(e, Error::UnknownName { .. }), "{tag}: {e}");
    }
}

#[test]
fn structural_problems() {
    let e = expect_err(
        "tip-not-below",
        scene_with(|s| s.replace("base_link = \"base\"", "base_link = \"finger\"")),
        &["hand", "not below base link `finger`"],
    );
    assert!(matches!(e, Error::Model { .. }));
    let e = expect_err(
        "planar",
        arm_with(|a| {
            a.replace("JTYPE", "planar").replace(
                "type=\"revolute\"><parent link=\"l1\"",
                "type=\"planar\"><parent link=\"l1\"",
            )
        }),
        &["j2", "planar"],
    );
    assert!(matches!(e, Error::Model { .. }), "{e}");
    let e = expect_err(
        "floating",
        arm_with(|_| {
            ARM.replace("MESH", "<sphere radius=\"0.01\"/>")
                .replace("JTYPE", "floating")
                .replace("ORIGIN", "0 0 0")
        }),
        &["j2", "floating"],
    );
    assert!(matches!(e, Error::Model { .. }), "{e}");
    let e = expect_err(
        "preshape-range",
        scene_with(|s| s.replace("jf = 0.5", "jf = 4.0")),
        &["jf", "4"],
    );
    assert!(matches!(e, Error::OutOfRange { .. }), "{e}");
}

#[test]
fn non_finite_numbers() {
    let e = expect_err(
        "nan-urdf",
        arm_with(|a| a.replace("rpy=\"0 0 0\"", "rpy=\"0 nan 0\"")),
        &["arm.urdf", "j2", "NaN"],
    );
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    let e = expect_err(
        "nan-scene",
        scene_with(|s| s.replace("rpy = [0.0, 0.0, 0.0]", "rpy = [0.0, nan, 0.0]")),
        &["scene.toml", "seed_grasp.rpy", "NaN"],
    );
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    let e = expect_err(
        "inf-pose",
        scene_with(|s| s.replace("xyz = [0.3, 0.0, 0.0]", "xyz = [inf, 0.0, 0.0]")),
        &["object.pose.xyz", "inf"],
    );
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
}

#[test]
fn values_out_of_range_or_shape() {
    let e = expect_err(
        "start-range",
        scene_with(|s| s.replace("start = [0.0]", "start = [2.0]")),
        &["task.start", "hinge", "2", "1.5"],
    );
    assert!(matches!(e, Error::OutOfRange { .. }), "{e}");
    let e = expect_err(
        "home-len",
        scene_with(|s| {
            s.replace("HOME", "")
                .replace("base_pose = {", "home = [0.0]\nbase_pose = {")
        }),
        &["robot.home", "expected 2", "got 1"],
    );
    assert!(matches!(e, Error::Dimension { .. }), "{e}");
    let e = expect_err(
        "margin",
        scene_with(|s| s.to_string() + "\n[collision]\nmargin = -0.1\n"),
        &["collision.margin", "-0.1"],
    );
    assert!(matches!(e, Error::OutOfRange { .. }), "{e}");
    expect_err(
        "allowed",
        scene_with(|s| s.to_string() + "\n[collision]\nallowed = [[\"l1\", \"wall\"]]\n"),
        &["wall"],
    );
    expect_err(
        "obstacle-kind",
        scene_with(|s| {
            s.to_string() + "\n[[obstacles]]\nname = \"w\"\nbox = [1.0, 1.0, 1.0]\nsphere = 0.2\n"
        }),
        &["obstacles[0] `w`", "exactly one"],
    );
    expect_err(
        "obstacle-size",
        scene_with(|s| s.to_string() + "\n[[obstacles]]\nname = \"w\"\nbox = [1.0, -1.0, 1.0]\n"),
        &["`w`", "box size[1]", "got -1"],
    );
}

#[test]
fn flat_planner_keys_of_format_1_are_refused_naming_their_new_place() {
    let e = scene_with(|s| format!("{s}\n[planner]\nmax_children = 4\n"));
    expect_err("flat-children", e, &["max_children", "[planner.discrete]"]);
    let e = scene_with(|s| format!("{s}\n[planner]\nfixed_epsilon2 = 0.3\n"));
    expect_err(
        "flat-fixed",
        e,
        &["fixed_epsilon2", "[planner.fixed] epsilon2"],
    );
    let e = scene_with(|s| format!("{s}\n[planner]\nmoves = 3\n"));
    expect_err("flat-moves", e, &["moves", "[planner.randomized]"]);
    // The new tables: checked, out-of-range values named with their table.
    let e = scene_with(|s| format!("{s}\n[planner.randomized]\nmoves = 0\n"));
    expect_err("zero-moves", e, &["planner.randomized.moves", "0"]);
    let e = scene_with(|s| format!("{s}\n[planner.discrete]\nmax_kids = 4\n"));
    expect_err("unknown-key", e, &["max_kids"]);
    // And accepted when right.
    let e = scene_with(|s| {
        format!(
            "{s}\n[planner]\nepsilon1 = 0.3\n\n[planner.discrete]\nmax_children = 4\n\n[planner.fixed]\nepsilon2 = 0.25\n"
        )
    });
    let (_c, _p, r) = load("new-tables", &e);
    let s = r.expect("the new tables load");
    assert_eq!(s.planner.discrete.max_children, 4);
    assert_eq!(s.planner.fixed.epsilon2, 0.25);
    assert_eq!(s.planner.bounds.epsilon1, 0.3);
}

/// The cube as a binary STL (12 triangles), for mesh files the tests place.
fn cube_stl() -> Vec<u8> {
    let v = |i: usize| [(i >> 2 & 1) as f32, (i >> 1 & 1) as f32, (i & 1) as f32];
    let faces = [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ];
    let mut out = vec![0u8; 80];
    out.extend((faces.len() as u32).to_le_bytes());
    for f in faces {
        out.extend([0u8; 12]);
        for i in f {
            for x in v(i) {
                out.extend((x * 0.05).to_le_bytes());
            }
        }
        out.extend([0u8; 2]);
    }
    out
}

fn with_mesh(uri: &str) -> Edit {
    let mut e = Edit::default();
    e.arm = e.arm.replace(
        r#"<box size="0.05 0.05 0.05"/>"#,
        &format!(r#"<mesh filename="{uri}"/>"#),
    );
    e
}

#[test]
fn no_command_runs_from_a_file_and_no_file_outside_its_folders_is_read() {
    // A mesh path that a shell would run: it is a file name, nothing runs.
    let marker = std::env::temp_dir().join(format!("cage-hostile-{}", std::process::id()));
    let uri = format!("$(touch {})", marker.display());
    let e = expect_err("shell", with_mesh(&uri), &["hand", "does not exist"]);
    assert!(matches!(e, Error::Mesh { .. }));
    assert!(!marker.exists(), "a command in a mesh path ran");
    // Backticks and xacro-style substitutions are names too.
    expect_err(
        "xacro",
        with_mesh("$(find my_robot)/meshes/palm.stl"),
        &["does not exist"],
    );
    // `package://..` is not a package name.
    let e = expect_err(
        "package-dotdot",
        with_mesh("package://../../etc/passwd"),
        &["package://../../etc/passwd", "hand"],
    );
    assert!(matches!(e, Error::Package { .. }), "{e}");
    // A real package whose path climbs out of it, and a relative path out of the URDF's
    // folder: refused, naming where it resolves.
    let c = Case::new("climb");
    std::fs::create_dir_all(c.dir.join("pkgs/mypkg")).unwrap();
    std::fs::write(c.dir.join("outside.stl"), cube_stl()).unwrap();
    std::fs::create_dir_all(c.dir.join("scene")).unwrap();
    let mut e = with_mesh("package://mypkg/../../outside.stl");
    e.scene = format!("package_paths = [\"../pkgs\"]\n{}", e.scene);
    for (name, text) in [
        ("arm.urdf", &e.arm),
        ("door.urdf", &e.door),
        ("scene.toml", &e.scene),
    ] {
        std::fs::write(c.dir.join("scene").join(name), text).unwrap();
    }
    let err = Scene::load(c.dir.join("scene/scene.toml"), &SceneOptions::default()).unwrap_err();
    assert!(err.to_string().contains("outside the folders"), "{err}");
    let e2 = with_mesh("../outside.stl");
    std::fs::write(c.dir.join("scene/arm.urdf"), &e2.arm).unwrap();
    let err = Scene::load(c.dir.join("scene/scene.toml"), &SceneOptions::default()).unwrap_err();
    assert!(err.to_string().contains("outside the folders"), "{err}");
    // A symlink inside the folder that points out of it: resolved, then refused.
    #[cfg(unix)]
    {
        std::os::unix::fs::symlink(c.dir.join("outside.stl"), c.dir.join("scene/palm.stl"))
            .unwrap();
        let e3 = with_mesh("palm.stl");
        std::fs::write(c.dir.join("scene/arm.urdf"), &e3.arm).unwrap();
        let err =
            Scene::load(c.dir.join("scene/scene.toml"), &SceneOptions::default()).unwrap_err();
        assert!(err.to_string().contains("outside the folders"), "{err}");
        // The same mesh inside the folder loads (the check is not refusing everything).
        std::fs::remove_file(c.dir.join("scene/palm.stl")).unwrap();
        std::fs::write(c.dir.join("scene/palm.stl"), cube_stl()).unwrap();
        Scene::load(c.dir.join("scene/scene.toml"), &SceneOptions::default()).unwrap();
    }
}

#[test]
fn huge_files_are_refused_before_they_are_read() {
    let c = Case::new("huge");
    // A 1 GB mesh (sparse: nothing is written) is refused by its size.
    let big = c.dir.join("big.stl");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(1 << 30)
        .unwrap();
    let mut e = with_mesh("big.stl");
    c.write("arm.urdf", &e.arm);
    c.write("door.urdf", &e.door);
    let p = c.write("scene.toml", &e.scene);
    let err = Scene::load(&p, &SceneOptions::default()).unwrap_err();
    assert!(err.to_string().contains("over the"), "{err}");
    // 10^7 triangles would be a 500 MB binary STL, refused by size as above; an OBJ under
    // the size limit with more triangles than cage accepts is refused by the count.
    let n = cage::geometry::MAX_MESH_TRIANGLES + 1;
    let mut obj = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\n");
    obj.push_str(&"f 1 2 3\n".repeat(n));
    let err = cage::geometry::load_mesh_bytes(obj.as_bytes(), Path::new("many.obj"), [1.0; 3])
        .unwrap_err();
    assert!(err.contains("triangles, over the"), "{err}");
    // A grasp file of more than a gigabyte, as a file claiming a billion grasps would be.
    let scene_text = std::mem::take(&mut e.scene);
    c.write("scene.toml", &scene_text);
    let grasps = c.dir.join("huge.grasps.json");
    std::fs::File::create(&grasps)
        .unwrap()
        .set_len((1 << 30) + 1)
        .unwrap();
    let s = cage::scene::Scene::load(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/manus-door.toml"),
        &SceneOptions::default(),
    )
    .unwrap();
    let err = cage::grasp::GraspSet::load(&s, &grasps).unwrap_err();
    assert!(err.to_string().contains("over the"), "{err}");
    let err = cage::planning::Plan::load(&grasps).unwrap_err();
    assert!(err.to_string().contains("over the"), "{err}");
}
