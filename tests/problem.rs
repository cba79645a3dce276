//! Problems built in code: the builder, its errors (the same as from a file), the default
//! hand, and the one-direction dependency rule (no algorithm imports the scene loader).
mod common;

use std::path::PathBuf;

use cage::collision::Obstacle;
use cage::math::pose_from_xyz_rpy;
use cage::model::{RobotModel, RobotOptions};
use cage::object::ArticulatedObject;
use cage::problem::Problem;
use cage::scene::{Scene, SceneOptions};
use common::scene_path;

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets")
}

fn cabinet(joints: &[&str]) -> cage::Result<ArticulatedObject> {
    ArticulatedObject::from_urdf_file(
        assets().join("objects/cabinet.urdf"),
        &joints.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
        "right_handle",
        pose_from_xyz_rpy(
            [0.9651, -0.52206, 0.75285],
            [0.0, 0.0, std::f64::consts::FRAC_PI_2],
        ),
        &Default::default(),
    )
}

fn wam() -> RobotModel {
    RobotModel::from_urdf_file(
        assets().join("robots/wam/wam.urdf"),
        &RobotOptions {
            base_link: "wam_pedestal".into(),
            tip_link: "bh_grasp".into(),
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn a_problem_in_code_equals_the_scene_files() {
    let s = Scene::load(scene_path("wam-easy"), &SceneOptions::default()).unwrap();
    let p = Problem::builder("wam-easy")
        .robot(wam(), pose_from_xyz_rpy([0.2, 0.3, 0.0], [0.0; 3]))
        .object(cabinet(&["right_door_hinge"]).unwrap())
        .obstacle(
            Obstacle::cuboid(
                "table",
                pose_from_xyz_rpy([0.9651, -0.52206, 0.37], [0.0; 3]),
                [0.72, 0.46, 0.74],
            )
            .unwrap(),
        )
        .task(vec![0.0], vec![std::f64::consts::FRAC_PI_2], 0.05)
        .build()
        .unwrap();
    assert_eq!(p.levels(), s.levels());
    assert_eq!(p.world.pair_counts(), s.world.pair_counts());
    assert_eq!(p.home, s.home);
    assert!(p.task_collision().is_none());
}

#[test]
fn builder_errors_name_the_element_and_value() {
    let base = || Problem::builder("x").robot(wam(), pose_from_xyz_rpy([0.2, 0.3, 0.0], [0.0; 3]));
    // A task outside the object's limits.
    let e = base()
        .object(cabinet(&["right_door_hinge"]).unwrap())
        .task(vec![0.0], vec![7.0], 0.05)
        .build()
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("task.goal") && e.contains("right_door_hinge") && e.contains('7'),
        "{e}"
    );
    // A missing part.
    let e = base()
        .task(vec![0.0], vec![1.0], 0.05)
        .build()
        .unwrap_err()
        .to_string();
    assert!(e.contains("no object"), "{e}");
    // A non-positive step.
    let e = base()
        .object(cabinet(&["right_door_hinge"]).unwrap())
        .task(vec![0.0], vec![1.0], 0.0)
        .build()
        .unwrap_err()
        .to_string();
    assert!(e.contains("task.step"), "{e}");
    // An unknown joint name, with the known ones.
    let e = cabinet(&["front_door"]).unwrap_err().to_string();
    assert!(
        e.contains("front_door") && e.contains("right_door_hinge"),
        "{e}"
    );
    // A home of the wrong length.
    let e = base()
        .home(vec![0.0; 3])
        .object(cabinet(&["right_door_hinge"]).unwrap())
        .task(vec![0.0], vec![1.0], 0.05)
        .build()
        .unwrap_err()
        .to_string();
    assert!(e.contains("robot.home") && e.contains("expected 7"), "{e}");
    // Two obstacles of one name.
    let box_ =
        || Obstacle::cuboid("t", pose_from_xyz_rpy([3.0, 0.0, 0.0], [0.0; 3]), [0.1; 3]).unwrap();
    let e = base()
        .object(cabinet(&["right_door_hinge"]).unwrap())
        .obstacles([box_(), box_()])
        .task(vec![0.0], vec![1.0], 0.05)
        .build()
        .unwrap_err()
        .to_string();
    assert!(e.contains("`t` is used twice"), "{e}");
}

/// A Panda-like hand: the tip (`tcp`) is a fixed child of `hand`, the fingers are children
/// of `hand` too, and `hand` is fixed to `link7`, which the last planned joint moves.
const PANDA_LIKE: &str = r#"<robot name="p">
  <link name="base"/>
  <link name="link7"><collision><geometry><cylinder radius="0.04" length="0.1"/></geometry></collision></link>
  <link name="hand"><collision><geometry><box size="0.05 0.2 0.06"/></geometry></collision></link>
  <link name="tcp"/>
  <link name="finger_l"><collision><geometry><box size="0.02 0.02 0.05"/></geometry></collision></link>
  <link name="finger_r"><collision><geometry><box size="0.02 0.02 0.05"/></geometry></collision></link>
  <joint name="j7" type="revolute"><parent link="base"/><child link="link7"/><axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="j_hand" type="fixed"><parent link="link7"/><child link="hand"/><origin xyz="0 0 0.1"/></joint>
  <joint name="j_tcp" type="fixed"><parent link="hand"/><child link="tcp"/><origin xyz="0 0 0.1"/></joint>
  <joint name="f_l" type="prismatic"><parent link="hand"/><child link="finger_l"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="f_r" type="prismatic"><parent link="hand"/><child link="finger_r"/><axis xyz="0 -1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/><mimic joint="f_l"/></joint>
</robot>"#;

#[test]
fn the_default_hand_is_every_link_rigid_with_the_tip_after_the_last_planned_joint() {
    let r = RobotModel::from_urdf_str(
        PANDA_LIKE,
        &RobotOptions {
            base_link: "base".into(),
            tip_link: "tcp".into(),
            ..Default::default()
        },
    )
    .unwrap();
    let mut names: Vec<String> = r
        .hand
        .iter()
        .map(|&l| r.tree.links[l].name.clone())
        .collect();
    names.sort();
    assert_eq!(names, ["finger_l", "finger_r", "hand", "tcp"]);
    // A tip that the last planned joint moves: the tip and everything below it.
    let r = RobotModel::from_urdf_str(
        PANDA_LIKE,
        &RobotOptions {
            base_link: "base".into(),
            tip_link: "link7".into(),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(r.hand.len(), 5);
    // A hand link that is not rigid with the tip: refused, naming it.
    let e = RobotModel::from_urdf_str(
        PANDA_LIKE,
        &RobotOptions {
            base_link: "base".into(),
            tip_link: "tcp".into(),
            hand_links: Some(vec!["hand".into(), "base".into()]),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("`base`") && e.contains("rigidly"), "{e}");
}

/// The algorithms take `&Problem`; only the edge (the scene loader itself) may name the
/// scene module. Fails on any `crate::scene` / `super::scene` import elsewhere in cage-core,
/// above a file's unit tests (its `#[cfg(test)]` module, last in the file: a test may load
/// a bundled scene).
#[test]
fn no_algorithm_imports_the_scene_module() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("crates/cage-core/src");
    let mut offenders = Vec::new();
    let mut stack = vec![src.clone()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs")
                && p.file_name().unwrap() != "scene.rs"
            {
                let text = std::fs::read_to_string(&p).unwrap();
                let lines: Vec<&str> = text.lines().collect();
                for (i, line) in lines.iter().enumerate() {
                    if line.trim() == "#[cfg(test)]"
                        && lines.get(i + 1).is_some_and(|l| l.starts_with("mod tests"))
                    {
                        break;
                    }
                    let code = line.split("//").next().unwrap_or("");
                    if code.contains("crate::scene") || code.contains("super::scene") {
                        offenders.push(format!("{}:{}: {}", p.display(), i + 1, line.trim()));
                    }
                }
            }
        }
    }
    assert!(
        offenders.is_empty(),
        "the scene loader is imported below it:\n{}",
        offenders.join("\n")
    );
}
