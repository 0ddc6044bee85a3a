//! The committed modelDescription/*.xml are exactly what the Rust variable tables generate (one
//! source of truth for value references), and are well-formed with consistent ModelStructure.

use std::path::PathBuf;

use epa::fmi::{xml, Causality};
use epa::fmus::MODELS;
use quick_xml::events::Event;

#[test]
fn committed_xml_matches_the_generated_one() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("modelDescription");
    for m in MODELS {
        let info = m.info();
        let path = dir.join(format!("{}.xml", info.identifier));
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        assert!(
            committed == xml::model_description(&info),
            "{} is stale: regenerate it with `cargo run --example fmu_xml` and commit it",
            path.display()
        );
    }
}

#[test]
fn xml_is_well_formed_and_indices_point_at_the_right_variables() {
    for m in MODELS {
        let info = m.info();
        let text = xml::model_description(&info);
        let mut reader = quick_xml::Reader::from_str(&text);
        let mut names = Vec::new();
        let mut outputs = Vec::new();
        let mut in_outputs = false;
        loop {
            match reader.read_event().expect("well-formed XML") {
                Event::Eof => break,
                Event::Start(e) | Event::Empty(e) => {
                    let tag = e.name().as_ref().to_string();
                    let attr =
                        |k: &str| e.attributes().flatten().find(|a| a.key.as_ref() == k).map(|a| a.value.to_string());
                    match tag.as_str() {
                        "ScalarVariable" => names.push(attr("name").unwrap()),
                        "Outputs" => in_outputs = true,
                        "Unknown" if in_outputs => outputs.push(attr("index").unwrap().parse::<usize>().unwrap()),
                        "fmiModelDescription" => assert_eq!(attr("guid").unwrap(), m.guid()),
                        _ => {}
                    }
                }
                Event::End(e) if e.name().as_ref() == "Outputs" => in_outputs = false,
                _ => {}
            }
        }
        assert_eq!(names.len(), info.variables.len());
        let expected: Vec<&str> =
            info.variables.iter().filter(|v| v.causality == Causality::Output).map(|v| v.name.as_str()).collect();
        let got: Vec<&str> = outputs.iter().map(|&i| names[i - 1].as_str()).collect();
        assert_eq!(got, expected, "{}", info.identifier);
    }
}

#[test]
fn controller_u_has_direct_feedthrough_and_plant_y_has_none() {
    let text = |id: &str| {
        let m = MODELS.iter().find(|m| m.info().identifier == id).unwrap();
        xml::model_description(&m.info())
    };
    // Controller: r = 1, y = 2, u = 3.
    assert!(text("EpaController").contains("<Outputs>\n      <Unknown index=\"3\" dependencies=\"1 2\"/>"));
    // Plant: y = 2 depends on no input.
    assert!(text("EpaPlant").contains("<Outputs>\n      <Unknown index=\"2\" dependencies=\"\"/>"));
}
