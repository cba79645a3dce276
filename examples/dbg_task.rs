use cage::planning::*;
use cage::scene::{Scene, SceneOptions};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let s = Scene::load(&args[1], &SceneOptions::default()).unwrap();
    let (g, _) = s.grasp_set(0, false, &cage::grasp::NoProgress).unwrap();
    let iters: usize = args[2].parse().unwrap();
    let seed: u64 = args.get(3).map(|a| a.parse().unwrap()).unwrap_or(0);
    let mut settings = TaskSettings::default();
    settings.motion.max_iterations = iters;
    let req = TaskRequest {
        plan: PlanRequest { planner: s.planner.planner, base: None, seed, settings: s.planner.clone() },
        q_start: Some(s.home.clone()),
        stages: s.stages.clone(),
        end: End::Stay,
        settings,
    };
    let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
    println!("{:?} {:.1} ms", t.status, t.seconds * 1e3);
    for sg in &t.segments { println!("  {} {:?} {} wp", t.stages[sg.stage].name, sg.kind, sg.q.len()); }
    if t.status.is_solved() {
        let seg = &t.segments[7]; println!("carry free {:?}", seg.kind);
        let (a, b) = (seg.q[0].clone(), seg.q.last().unwrap().clone());
        println!("carry free: from {:?}\n to {:?}", a, b);
        let held = s.with_items(&[cage::item::ItemState::Held]).unwrap();
        for seed in 0..5u64 {
            let mut ms = MotionSettings::default(); ms.max_iterations = 200000;
            let m = plan_motion(&held, &t.base, &seg.rho[0], &a, &b, &ms, &mut cage::rng::stream(seed, cage::rng::Stream::Motion{segment: 9}), &Termination::new(None, None)).unwrap();
            match m { Ok(m) => println!("seed {seed}: {} iterations {} nodes {:.1} ms", m.iterations, m.nodes, m.seconds*1e3), Err(f) => println!("seed {seed}: fail {}", f.reason) }
            let empty = s.with_items(&[cage::item::ItemState::Resting(cage::math::pose_from_xyz_rpy([5.0,5.0,5.0],[0.0;3]))]).unwrap();
            let m = plan_motion(&empty, &t.base, &seg.rho[0], &a, &b, &ms, &mut cage::rng::stream(seed, cage::rng::Stream::Motion{segment: 9}), &Termination::new(None, None)).unwrap();
            match m { Ok(m) => println!("   without the mug: {} iterations {:.1} ms", m.iterations, m.seconds*1e3), Err(f) => println!("   without: fail {}", f.reason) }
        }
        let r = validate_task(&s, &g, &t, Some(&s.home), None, &ValidationOptions::from(&s.planner));
        println!("valid: {r}");
        let traj = time_task(&s, &t, &s.limits).unwrap();
        let r = validate_trajectory(&s, &traj, &t.base, Some(&s.home));
        println!("trajectory {:.2} s valid: {r}", traj.duration());
    }
}
#[allow(dead_code)]
fn unused() {}
