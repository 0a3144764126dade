//! Golden pictures: the route map of a spot job (one sortie and several)
//! and the picture of an area job in sorties, written by `plan --svg` and
//! compared byte for byte with `missions/golden/*.svg`; and every legend
//! entry of every picture explains something drawn on the map.
//!
//! Regenerate with `UPDATE_GOLDEN=1 cargo test --release --test golden_svg`.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// (golden name, scenario, extra `plan` flags)
const PICTURES: [(&str, &str, &[&str]); 4] = [
    (
        "paper-30-obstacles.route.svg",
        "paper-30-obstacles.json",
        &[],
    ),
    (
        "paper-30-obstacles.sorties.svg",
        "paper-30-obstacles.json",
        &[
            "--tank-l",
            "10",
            "--flow-lpm",
            "1.2",
            "--endurance-s",
            "600",
        ],
    ),
    ("area-field.svg", "area-field.json", &[]),
    (
        "area-field.sorties.svg",
        "area-field.json",
        &["--tank-l", "10"],
    ),
];

fn picture(scenario: &str, flags: &[&str]) -> String {
    let d = tempfile::tempdir().expect("tmp");
    let svg = d.path().join("p.svg");
    let o = Command::new(env!("CARGO_BIN_EXE_sprayplan"))
        .arg("plan")
        .arg(root().join("missions").join(scenario))
        .args(flags)
        .args(["--iterations", "30", "--quiet", "--svg"])
        .arg(&svg)
        .output()
        .expect("sprayplan runs");
    assert!(
        o.status.success(),
        "{scenario}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::read_to_string(&svg).expect("svg written")
}

/// The class tokens of the elements drawn on the map (before the legend).
fn drawn_classes(svg: &str) -> BTreeSet<String> {
    let map = &svg[..svg.find(r#"<g class="legend""#).expect("a legend")];
    map.split(r#"class=""#)
        .skip(1)
        .flat_map(|rest| {
            rest[..rest.find('"').unwrap_or(0)]
                .split_whitespace()
                .map(str::to_string)
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The classes the legend's entries explain, in order.
fn legend_classes(svg: &str) -> Vec<String> {
    svg.split(r#"<g class="legend-entry" data-for=""#)
        .skip(1)
        .map(|rest| rest[..rest.find('"').unwrap_or(0)].to_string())
        .collect()
}

/// Every legend entry has something drawn for it.
fn legend_is_what_is_drawn(name: &str, svg: &str) {
    let drawn = drawn_classes(svg);
    let legend = legend_classes(svg);
    assert!(!legend.is_empty(), "{name}: no legend");
    for class in &legend {
        assert!(
            drawn.contains(class),
            "{name}: the legend lists {class:?} but nothing of it is drawn"
        );
    }
    let unique: BTreeSet<&String> = legend.iter().collect();
    assert_eq!(unique.len(), legend.len(), "{name}: an entry twice");
}

#[test]
fn golden_pictures_match() {
    let update = std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1");
    let mut failures = Vec::new();
    for (name, scenario, flags) in PICTURES {
        let svg = picture(scenario, flags);
        legend_is_what_is_drawn(name, &svg);
        let path = root().join("missions/golden").join(name);
        if update {
            std::fs::write(&path, &svg).expect("write golden");
            continue;
        }
        match std::fs::read_to_string(&path) {
            Ok(expected) if expected == svg => {}
            Ok(_) => failures.push(format!("{name} differs")),
            Err(_) => failures.push(format!("{name} is missing")),
        }
    }
    assert!(
        failures.is_empty(),
        "{}\nregenerate with UPDATE_GOLDEN=1 cargo test --release --test golden_svg",
        failures.join("\n")
    );
}

#[test]
fn an_area_picture_draws_and_names_what_an_operator_judges_a_plan_by() {
    let svg = picture("area-field.json", &["--tank-l", "10"]);
    let drawn = drawn_classes(&svg);
    let legend = legend_classes(&svg);
    for class in [
        "field",
        "nospray",
        "blocking",
        "overflown",
        "margin",
        "headland",
        "swath",
        "ring-line",
        "swath-line",
        "turn",
        "transit",
        "breakpoint",
        "home",
    ] {
        assert!(drawn.contains(class), "{class} not drawn");
        assert!(
            legend.iter().any(|c| c == class),
            "{class} not in the legend"
        );
    }
    // seven sorties, each in the legend, six breakpoints between them
    for k in 1..=7 {
        assert!(legend.contains(&format!("s{k}")), "sortie {k}");
    }
    assert!(!legend.contains(&"s8".to_string()));
    assert_eq!(svg.matches(r#"<circle class="breakpoint""#).count(), 6);
    // what the spot picture shows and this one does not: not in its legend
    for class in ["route", "detour", "spray"] {
        assert!(!legend.iter().any(|c| c == class), "{class} listed");
    }
    assert!(!svg.contains("F = "), "the spot fitness is no area figure");
    // the title: field, hectares, covered, litres, sorties, job time
    let title = svg
        .lines()
        .find(|l| l.contains(r#"font-size="18""#))
        .expect("a title");
    assert!(
        title
            .contains(">area-field — 1.30 ha, 98.8 % covered, 69.5 L, 7 sorties, job time 47m51s<"),
        "{title}"
    );
}

#[test]
fn a_spot_picture_lists_only_what_it_draws() {
    // paper-30 has no obstacle: no obstacle, margin or detour entry
    let svg = picture("paper-30.json", &[]);
    legend_is_what_is_drawn("paper-30", &svg);
    let legend = legend_classes(&svg);
    assert_eq!(legend, ["field", "route", "spray", "home"]);
}

#[test]
#[should_panic(expected = "the legend lists \"detour\" but nothing of it is drawn")]
fn the_legend_check_fails_on_an_entry_with_nothing_drawn() {
    let svg = picture("paper-30.json", &[]);
    // a legend entry for detour legs on a map that draws none
    let bad = svg.replacen(
        r#"<g class="legend-entry" data-for="route""#,
        r#"<g class="legend-entry" data-for="detour"><text>detour leg</text></g><g class="legend-entry" data-for="route""#,
        1,
    );
    legend_is_what_is_drawn("edited", &bad);
}
