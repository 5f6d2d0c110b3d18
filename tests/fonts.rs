//! The page's typeface (data/fonts, cut by tools/fonts/subset.sh) holds every character the app
//! can write: a glyph missing from it would show as a box.

use skrifa::MetadataProvider;
use skrifa::raw::TableProvider;

const FONT: &[u8] = include_bytes!("../data/fonts/ubuntu-light-fallgen.ttf");

fn repo(path: &str) -> String {
    std::fs::read_to_string(format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).expect(path)
}

#[test]
fn the_page_font_holds_every_character_the_app_writes() {
    let font = skrifa::FontRef::new(FONT).expect("a font");
    let charmap = font.charmap();
    let mut text = String::new();
    // What the page is built from (the evaluation writes its tables for the docs, not the page).
    for dir in ["src/app", "src/score", "src/motion", "src/vae", "src/performer", "src/dataset"] {
        let mut files: Vec<_> = std::fs::read_dir(format!("{}/{dir}", env!("CARGO_MANIFEST_DIR")))
            .expect(dir)
            .map(|e| e.expect("an entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == "rs"))
            .collect();
        files.sort();
        for f in files {
            text.push_str(&std::fs::read_to_string(&f).expect("a source file"));
        }
    }
    text.push_str(&repo("data/ontology.json"));
    text.push_str(&repo("www/index.html"));
    // Every printable Latin character, for the names of people's files and trials.
    text.extend((0x20u32..0x7f).chain(0xa0..0x180).filter_map(char::from_u32));
    let mut missing: Vec<char> =
        text.chars().filter(|c| !c.is_control() && charmap.map(*c).is_none()).collect();
    missing.sort_unstable();
    missing.dedup();
    assert!(missing.is_empty(), "characters the page font lacks: {missing:?}");
    // It is a cut: what it leaves out falls back to egui's icon font or a box.
    assert!(charmap.map('\u{0416}').is_none(), "Cyrillic was cut");
}

#[test]
fn the_page_font_is_renamed_as_its_licence_asks() {
    let font = skrifa::FontRef::new(FONT).expect("a font");
    let name = font.name().expect("a name table");
    let family: Vec<String> = name
        .name_record()
        .iter()
        .filter(|r| r.name_id() == skrifa::raw::types::NameId::FAMILY_NAME)
        .filter_map(|r| r.string(name.string_data()).ok().map(|s| s.chars().collect()))
        .collect();
    assert!(!family.is_empty());
    assert!(family.iter().all(|f| f == "Ubuntu Light derivative fallgen"), "{family:?}");
    assert!(repo("data/fonts/LICENSE-UFL-1.0.txt").contains("UBUNTU FONT LICENCE"));
}
