//! Generate the FMUs' modelDescription.xml (and documentation pages) from the Rust variable tables.
//!
//! `cargo run --example fmu_xml`                 rewrite modelDescription/<id>.xml (the committed copies)
//! `cargo run --example fmu_xml -- --stage DIR`  write DIR/<id>/modelDescription.xml and
//!                                               DIR/<id>/documentation/index.html (fmu-build/build.sh)

use std::path::PathBuf;

use epa::fmi::xml;
use epa::fmus::MODELS;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.as_slice() {
        [] => {
            let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("modelDescription");
            for m in MODELS {
                let info = m.info();
                let path = dir.join(format!("{}.xml", info.identifier));
                std::fs::write(&path, xml::model_description(&info))?;
                println!("wrote {}", path.display());
            }
        }
        [flag, dir] if flag == "--stage" => {
            for m in MODELS {
                let info = m.info();
                let root = PathBuf::from(dir).join(info.identifier);
                std::fs::create_dir_all(root.join("documentation"))?;
                std::fs::write(root.join("modelDescription.xml"), xml::model_description(&info))?;
                std::fs::write(root.join("documentation").join("index.html"), xml::documentation_html(&info))?;
                println!("staged {}", root.display());
            }
        }
        _ => anyhow::bail!("usage: fmu_xml [--stage DIR]"),
    }
    Ok(())
}
