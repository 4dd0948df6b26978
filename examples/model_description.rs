//! Writes `modelDescription.xml` (or, with `--html`, the FMU's documentation page;
//! with `--fmi3`, the FMI 3.0 archive's `modelDescription.xml`, which is generated at
//! build time and not committed) from the compiled variable table:
//! `cargo run --example model_description > modelDescription.xml`
//! (a test fails whenever the committed file is not the current output).

use qzs_isolator::fmi::model_description::{documentation_html, model_description_xml};

fn main() {
    let fmi3 = std::env::args().any(|a| a == "--fmi3");
    let html = std::env::args().any(|a| a == "--html");
    if fmi3 && html {
        print!(
            "{}",
            qzs_isolator::fmi::fmi3::model_description::documentation_html()
        );
    } else if fmi3 {
        print!(
            "{}",
            qzs_isolator::fmi::fmi3::model_description::model_description_xml()
        );
    } else if std::env::args().any(|a| a == "--html") {
        print!("{}", documentation_html());
    } else {
        print!("{}", model_description_xml());
    }
}
