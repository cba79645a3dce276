//! The bundled scenes: each loads, its home configuration is free, its seed grasp is clear
//! of the handle and reachable collision-free at the start of the task. (Held rigidly, the
//! seed grasp cannot finish most tasks: that is what the relaxed grasp set is for. WAM-easy,
//! the paper's case with the smallest gain, can: pinned below.)

mod common;

use cage::scene::{Scene, SceneOptions};
use common::{SCENES, reach, scene_path};

#[test]
fn every_scene_loads_and_checks() {
    for name in SCENES {
        let s = Scene::load(scene_path(name), &SceneOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let r = s.check();
        assert!(
            !r.home.in_collision,
            "{name}: home collides: {:?}",
            r.home.contacts
        );
        assert!(
            r.seed_grasp.clearance > 0.0005,
            "{name}: seed grasp clearance {}",
            r.seed_grasp.clearance
        );
        assert!(
            r.seed_grasp.clearance < 0.05,
            "{name}: seed grasp {} m from the handle is not closed around it",
            r.seed_grasp.clearance
        );
        assert!(
            !r.seed_grasp.hits_environment,
            "{name}: seed grasp hits the environment"
        );
        assert!(r.robot.dof >= 6, "{name}");
        assert_eq!(r.object.joints.len(), r.task.start.len(), "{name}");
        assert!(
            r.collision.self_pairs_checked > 0,
            "{name}: no self pairs checked"
        );
    }
}

#[test]
fn seed_grasp_reachable_at_start() {
    let mut cases: Vec<(&str, &str)> = SCENES.iter().map(|n| (*n, "start")).collect();
    cases.push(("wam-easy", "goal"));
    for (name, what) in cases {
        let s = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
        {
            let rho = if what == "start" {
                s.start.clone()
            } else {
                s.goal.clone()
            };
            let target = s.grasp_in_world(&s.seed_grasp, &rho, &mut s.object.data());
            let world = s.world.clone();
            let q = reach(&s.robot, &s.base_pose, &target, 7, |q| {
                let mut d = world.data();
                !world.in_collision(&s.base_pose, q, &rho, &mut d)
            });
            let q = q.unwrap_or_else(|| {
                panic!(
                    "{name}: seed grasp not reachable collision-free at the {what} (rho = {rho:?})"
                )
            });
            // Verify independently of the solver: FK puts the tip on the target.
            let mut kd = s.robot.data();
            let tip = s.robot.forward_kinematics(&q, &s.base_pose, &mut kd);
            let (dt, da) = cage::math::pose_distance(&tip, &target);
            assert!(dt < 1e-5 && da < 1e-5, "{name}: {dt} {da}");
            assert!(s.robot.tree.within_limits(&q));
        }
    }
}

#[test]
fn models_are_shareable_across_threads() {
    fn assert_send_sync<T: Send + Sync>() {}
    assert_send_sync::<cage::RobotModel>();
    assert_send_sync::<cage::collision::CollisionWorld>();
    assert_send_sync::<Scene>();
}

/// Algorithm 1's feasibility pass at the nominal base: at every step of the task some grasp of
/// the bundled set (a contact grasp at the goal) has a collision-free IK solution. Holds for
/// four scenes; the Manus door is feasible this way only to about 60 degrees (see
/// docs/decisions.md), which the planner work has to take up.
#[test]
fn every_step_has_a_reachable_grasp_at_the_nominal_base() {
    use cage::grasp::GraspSet;
    use cage::ik::{IkWorkspace, collision_free};
    for name in ["wam-easy", "wam-harder", "puma-cupboard", "panda-drawer"] {
        let s = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
        let set = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
        let ik = s.ik().unwrap();
        let n = ((s.goal[0] - s.start[0]).abs() / s.step).ceil() as usize;
        let mut ws = IkWorkspace::new(&s.robot);
        let mut q = vec![0.0; s.robot.dof()];
        for i in 0..=n {
            let rho = vec![s.start[0] + (s.goal[0] - s.start[0]) * i as f64 / n as f64];
            let task = s.object.task_frame(&rho, &mut s.object.data());
            let mut cd = s.world.data();
            let mut free = collision_free(&s.world, &s.base_pose, &rho, &mut cd);
            let found = set
                .grasps
                .iter()
                .enumerate()
                .filter(|(k, _)| i < n || set.contact.contains(k))
                .any(|(_, g)| {
                    let target = s.base_pose.inverse() * task * g;
                    cage::ik::IkSolver::solve_near(
                        &**ik, &target, &s.home, &mut ws, &mut free, &mut q,
                    )
                    .solved
                });
            assert!(
                found,
                "{name}: no grasp reachable collision-free at step {i} of {n} (rho = {rho:?})"
            );
        }
    }
}
