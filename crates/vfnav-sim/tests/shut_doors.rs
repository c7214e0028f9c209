//! Doors shut at run time: the world blocks and draws them, the plan's world is untouched, and an
//! environment can run an episode whose only way is shut.
#![allow(clippy::unwrap_used)]

use std::sync::Arc;

use vfnav_sim::{Action, Env, EnvConfig, HouseParams, World, generate_house, sample_episode};

#[test]
fn a_shut_door_blocks_the_way_and_the_plan_world_keeps_it_open() {
    let plan = generate_house(&HouseParams::default(), 7).unwrap();
    let world = Arc::new(World::furnished(&plan, 7).unwrap());
    let ep = sample_episode(&world, 1, 0, &vfnav_sim::EpisodeParams::evaluation()).unwrap();
    let start = [ep.start.x, ep.start.y];
    let open = world.distance_field(ep.goal).unwrap().at(start);
    assert!(open.is_finite());
    // Shut every open door: nothing is reachable from another room.
    let all: Vec<usize> = (0..plan.doors.len()).filter(|&d| plan.doors[d].open).collect();
    let shut = Arc::new(world.with_doors_shut(&all).unwrap());
    assert!(shut.scene().plan.doors.iter().all(|d| !d.open));
    assert!(!shut.distance_field(ep.goal).unwrap().at(start).is_finite());
    assert_eq!(world.distance_field(ep.goal).unwrap().at(start), open, "the plan's world is unchanged");
    assert!(world.scene().plan.doors.iter().filter(|d| d.open).count() == all.len());
    // A door the plan lacks is an error naming it.
    let e = world.with_doors_shut(&[plan.doors.len()]).unwrap_err().to_string();
    assert!(e.contains(&format!("door {}", plan.doors.len())), "{e}");

    // The environment refuses such an episode unless told it may have no way; then it runs,
    // with finite rewards.
    let cfg = EnvConfig { panorama: None, forward: None, ..EnvConfig::default() };
    assert!(Env::new(Arc::clone(&shut), cfg, 1).reset(ep.clone()).is_err());
    let mut env = Env::new(shut, EnvConfig { unreachable_goals: true, ..cfg }, 1);
    env.reset(ep).unwrap();
    for a in [Action::Forward, Action::Left, Action::Forward] {
        assert!(env.step(a).unwrap().reward.is_finite());
    }
    assert!(!env.distance_to_goal().is_finite());
}
