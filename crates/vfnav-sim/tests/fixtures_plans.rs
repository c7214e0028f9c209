//! Every plan in `fixtures/plans/` (the R2V slice) furnishes as a home, and yields evaluation
//! episodes or a clear reason why not.

use std::path::{Path, PathBuf};

use vfnav_floorplan::{Building, BuildingParams, R2vParams, import_r2v};
use vfnav_sim::{EpisodeParams, FurnishStyle, SimError, World, sample_episode};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("fixture folder") {
        let p = e.expect("entry").path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|e| e == "txt") {
            out.push(p);
        }
    }
}

#[test]
fn every_r2v_plan_furnishes_and_gives_episodes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/plans/r2v/plans");
    let mut list = Vec::new();
    files(&root, &mut list);
    list.sort();
    assert_eq!(list.len(), 357);
    let (mut ok, mut refused) = (0, Vec::new());
    let results: Vec<_> = std::thread::scope(|s| {
        let chunks: Vec<_> = list.chunks(list.len().div_ceil(2)).collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                s.spawn(move || {
                    chunk
                        .iter()
                        .map(|f| {
                            let text = std::fs::read_to_string(f).expect("readable");
                            let plan = import_r2v(
                                &text,
                                &R2vParams { m_per_px: None, name: f.display().to_string() },
                            )
                            .expect("imports")
                            .plan;
                            // A flat is furnished as a home (the benchmark's R2V rows depend on it).
                            let building =
                                Building::new(plan.clone(), BuildingParams::default()).expect("analyses");
                            assert_eq!(
                                FurnishStyle::Auto.resolve(&building),
                                FurnishStyle::Home,
                                "{}",
                                f.display()
                            );
                            let world = World::furnished(&plan, 0).expect("furnishes");
                            (
                                f.clone(),
                                world.scene().furniture.len(),
                                sample_episode(&world, 0, 0, &EpisodeParams::evaluation()),
                            )
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("thread")).collect()
    });
    let mut furnished = 0;
    for (f, pieces, ep) in results {
        furnished += usize::from(pieces > 0);
        match ep {
            Ok(e) => {
                assert!(e.geodesic_m >= 3.0 && e.start_room != e.goal_room, "{}", f.display());
                ok += 1;
            }
            Err(SimError::NoEpisodes { reason, .. }) => refused.push((f, reason)),
            Err(e) => panic!("{}: unexpected error {e}", f.display()),
        }
    }
    // Real flats are small: a few have no two rooms 3 m apart that the robot can reach.
    assert!(ok >= 340, "{ok} of 357 plans gave an episode; refused: {refused:?}");
    assert!(furnished >= 340, "{furnished} of 357 plans got furniture");
    for (f, reason) in &refused {
        assert!(!reason.is_empty(), "{}", f.display());
    }
}
