//! Teach 木, write others (Li et al. 2018): stroke matching, the library,
//! composition from hanzi-writer-data layouts, recognition, segmentation.
#![allow(clippy::unwrap_used)] // helpers fail the test loudly, by design

use lfd_core::character::{
    layouts_from_json, synthetic_demos, HandVariation, Layout, LibraryParams, Placement,
    StrokeLibrary,
};
use lfd_core::trajectory::Demonstration;

fn layouts() -> Vec<Layout> {
    layouts_from_json(include_str!("../../assets/layouts/layouts.json")).unwrap()
}

fn layout(c: &str) -> Layout {
    layouts().into_iter().find(|l| l.character == c).unwrap()
}

/// The canvas box the sample session writes in.
const BOX: Placement = Placement {
    origin: [-150.0, -150.0],
    scale: 300.0,
};

fn taught(seed: u64) -> (StrokeLibrary, Vec<Demonstration>) {
    let mu = layout("木");
    let demos = synthetic_demos(&mu, 5, seed, BOX, &HandVariation::default()).unwrap();
    let library = LibraryParams::default().teach(&mu, &demos, &[]).unwrap();
    (library, demos)
}

#[test]
fn explore() {
    let (library, _) = taught(2018);
    for p in &library.primitives {
        println!("{} len {:.1} dur {:.2}", p.name, p.length, p.duration);
    }
    println!("placement {:?}", library.placement);
    for a in &library.primitives {
        for b in &library.primitives {
            print!(
                "{:.3} ",
                lfd_core::character::mean_dtw_distance(&a.shape, &b.shape).unwrap()
            );
        }
        println!();
    }
    let all = layouts();
    for l in &all {
        let c = library.compose(l, BOX.shifted(1.2), 60).unwrap();
        println!(
            "{}: complete {} strokes {:?} missing {:?}",
            l.character,
            c.is_complete(),
            c.strokes
                .iter()
                .map(|s| (
                    s.primitive.clone(),
                    (s.match_distance * 1000.0).round() / 1000.0,
                    (s.layout_distance * 1000.0).round() / 1000.0
                ))
                .collect::<Vec<_>>(),
            c.missing
                .iter()
                .map(|m| (
                    m.layout_stroke,
                    m.closest.clone(),
                    (m.distance * 1000.0).round() / 1000.0
                ))
                .collect::<Vec<_>>()
        );
    }
    let writable: Vec<String> = library
        .writable(&all)
        .iter()
        .map(|l| l.character.clone())
        .collect();
    println!("writable {writable:?}");
    for c in ["不", "本", "十", "大", "人", "土", "工", "王", "下", "上"] {
        let held = synthetic_demos(&layout(c), 1, 77, BOX, &HandVariation::default()).unwrap();
        let ranked = library.recognise(&held[0], &all).unwrap();
        println!(
            "{c}: {:?}",
            ranked
                .iter()
                .take(3)
                .map(|r| (r.character.clone(), (r.distance * 1000.0).round() / 1000.0))
                .collect::<Vec<_>>()
        );
    }
}
