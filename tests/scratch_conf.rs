mod common;
use qfi::fuzzy::format::{read_engine, ReadOptions, dataset::read_dataset};
#[test]
fn scratch() {
    for dir in [common::DEBIAN_EXAMPLES.to_string(), common::shared_dir().join("fuzzylite-cases/fuzzylite-cpp").display().to_string()] {
    for p in common::fll_with_fld(std::path::Path::new(&dir)) {
        let e = match read_engine(&p, ReadOptions::default()) { Ok(e) => e, Err(e) => { println!("LOADERR {e}"); continue } };
        let ds = read_dataset(&p.with_extension("fld")).unwrap();
        println!("{} {:?}", p.display(), common::mismatches(&e, &ds, 1e-6, true));
    }}
}
