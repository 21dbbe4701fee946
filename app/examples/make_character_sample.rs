//! Writes `assets/sample-mu-session.json`: the character 木 written five
//! times — synthetic, made by this project to stand in for a person (as Li
//! et al. 2018's operator wrote it five times for Baxter): hanzi-writer-data's
//! stroke medians with a human-like hand (`lfd_core::character::
//! synthetic_demos`: size, place, slant, rotation, moved stroke ends, bends,
//! minimum-jerk speed profiles of their own speed and warp, pen-up pauses,
//! tremor; 60 Hz), fixed seed 2018. Run: `cargo run -p lfd-studio --example
//! make_character_sample`.

use lfd_core::character::{synthetic_demos, HandVariation};
use lfd_studio::characters::{layout, SAMPLE_BOX};
use lfd_studio::session::{CharacterSettings, Content, View};
use lfd_studio::Session;

fn main() {
    let mu = layout('木').expect("the layouts ship 木 (run assets/layouts/fetch.sh)");
    let demos = synthetic_demos(mu, 5, 2018, SAMPLE_BOX, &HandVariation::default())
        .expect("the layout is valid");
    let mut session = Session {
        content: Content {
            demos: lfd_studio::session::shared_demos(demos),
            characters: CharacterSettings {
                taught: Some('木'),
                written: vec!['不'],
                ..CharacterSettings::default()
            },
            ..Content::default()
        },
        ..Session::default()
    };
    session.view.view = View::Characters;
    session.view.stroke_is_demo = false;
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/sample-mu-session.json"
    );
    std::fs::write(path, session.to_json() + "\n").expect("write the sample session");
    println!("wrote {path}");
}
