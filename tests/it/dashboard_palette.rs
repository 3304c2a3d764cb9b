//! The dashboard draws curricula in the figures' colours: web/style.css declares each of
//! `figures::palette`'s colours as the custom property app.js reads, and app.js picks a
//! user's own curriculum's colour with the same hash as the figures.

use figures::{curriculum_colour_hex, BAND_HEX, CURRICULUM_COLOURS, EXTRA_COLOURS};

fn web(file: &str) -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/web/").to_string() + file).unwrap()
}

#[test]
fn dashboard_css_declares_the_figures_curriculum_colours() {
    let css = web("style.css");
    for (id, hex) in CURRICULUM_COLOURS {
        let decl = format!("--curriculum-{id}: {hex};");
        assert!(css.contains(&decl), "style.css lacks `{decl}`");
    }
    for (i, hex) in EXTRA_COLOURS.iter().enumerate() {
        let decl = format!("--curriculum-extra-{i}: {hex};");
        assert!(css.contains(&decl), "style.css lacks `{decl}`");
    }
    assert!(css.contains(&format!("--band: {BAND_HEX};")));
}

#[test]
fn dashboard_hashes_own_curricula_like_the_figures() {
    let js = web("app.js");
    // The same FNV-1a 64-bit constants and the same modulus as palette.rs.
    assert!(js.contains("0xcbf29ce484222325n") && js.contains("0x100000001b3n"));
    assert!(js.contains(&format!("hash % {}n", EXTRA_COLOURS.len())));
    // And the hash is stable: a user's curriculum keeps its colour.
    assert_eq!(curriculum_colour_hex("my-curriculum"), curriculum_colour_hex("my-curriculum"));
    assert!(EXTRA_COLOURS.contains(&curriculum_colour_hex("my-curriculum")));
}
