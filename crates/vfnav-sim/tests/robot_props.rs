//! Properties of the robot in random furnished houses: random action sequences never leave it
//! inside an obstacle or outside the building; same seeds, same bytes.

use std::sync::Arc;

use proptest::prelude::*;
use vfnav_sim::{Action, Env, EnvConfig, EpisodeParams, HouseParams, World, generate_house, sample_episode};

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn random_actions_stay_in_free_space(house in 0u64..1000, furnish_seed in 0u64..1000, actions in prop::collection::vec(1usize..4, 150)) {
        let plan = generate_house(&HouseParams::default(), house).unwrap();
        let world = Arc::new(World::furnished(&plan, furnish_seed).unwrap());
        let cfg = EnvConfig { panorama: None, forward: None, max_steps: 1000, ..EnvConfig::default() };
        let mut env = Env::new(world.clone(), cfg, furnish_seed);
        let ep = sample_episode(&world, house, 0, &EpisodeParams::evaluation()).unwrap();
        env.reset(ep).unwrap();
        for a in actions {
            env.step(Action::from_index(a).unwrap()).unwrap();
            let p = env.observation().pose;
            prop_assert!(world.nav().is_free([p.x, p.y]), "robot at {:?} is not in free space", p);
            prop_assert!(world.building().room_near([p.x, p.y], 0.2).is_some(), "robot at {:?} left the building", p);
            for f in &world.scene().furniture {
                prop_assert!(!f.shape.contains([p.x, p.y], 0.15 - 1e-9), "robot at {:?} inside {:?}", p, f);
            }
        }
    }
}

#[test]
fn same_seed_same_images() {
    let plan = generate_house(&HouseParams::default(), 42).unwrap();
    let run = || {
        let world = Arc::new(World::furnished(&plan, 3).unwrap());
        let mut env = Env::new(world.clone(), EnvConfig { jitter: true, ..EnvConfig::default() }, 9);
        env.reset(sample_episode(&world, 0, 0, &EpisodeParams::evaluation()).unwrap()).unwrap();
        for a in [Action::Forward, Action::Left, Action::Forward] {
            env.step(a).unwrap();
        }
        let o = env.observation().clone();
        (o.panorama.unwrap().data, o.forward.unwrap().data, o.pose.x.to_bits(), o.odometry.d.to_bits())
    };
    assert_eq!(run(), run());
}
