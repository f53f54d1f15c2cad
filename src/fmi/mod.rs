//! FMI (the Functional Mock-up Interface, version 2.0): qfi's controllers out as FMUs
//! ([`export`]), and FMUs in.
//!
//! An FMU is a zip archive: `modelDescription.xml` (the variables, their value references,
//! causality and variability, and what the FMU can do), a shared library per platform under
//! `binaries/` exporting the standard's C functions, and, for a source FMU, its C under
//! `sources/`. qfi writes FMI 2.0 Co-Simulation FMUs for linux64, built by the host's C
//! compiler from the C that `kb export-c` and `gate export-c` generate, with their sources.
//!
//! The C interface is declared in qfi's own `qfi_fmi2.h` (from the specification; the tests
//! compile the FMUs against the standard's headers too, which FMPy ships).

pub mod archive;
pub mod build;
pub mod description;
pub mod export;
pub mod guard;
pub mod import;

/// The FMI 2.0 interface as qfi declares it, shipped in every FMU's sources.
pub const FMI2_HEADER: &str = include_str!("c/qfi_fmi2.h");

/// The Co-Simulation interface of an exported controller, shipped in its sources.
pub const FMI2_CS_SOURCE: &str = include_str!("c/qfi_fmi2_cs.c");

/// The platform directory of the binaries qfi builds: FMI 2.0's name for x86-64 Linux.
pub const PLATFORM: &str = "linux64";

/// Whether this host builds binaries for [`PLATFORM`].
pub fn host_is_linux64() -> bool {
    cfg!(all(target_os = "linux", target_arch = "x86_64"))
}

/// Text for an XML attribute value: `&`, `<`, `>`, `"` and `'` escaped, and the characters XML
/// 1.0 cannot hold (controls but tab, line feed and carriage return) as `?`; tab, line feed
/// and carriage return as character references, so that they survive attribute normalisation.
pub fn xml_attr(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => out.push('?'),
            c => out.push(c),
        }
    }
    out
}

/// A real number as FMI's XML writes it (`xs:double`): the shortest text that reads back to
/// the same value, `INF`, `-INF`, `NaN`.
pub fn xml_real(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x == f64::INFINITY {
        "INF".into()
    } else if x == f64::NEG_INFINITY {
        "-INF".into()
    } else {
        format!("{x:?}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attribute_text_escapes_what_xml_reserves() {
        assert_eq!(xml_attr("a<b & \"c\" 'd'>\n\u{1}"), "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;&#10;?");
        assert_eq!(xml_real(0.1), "0.1");
        assert_eq!(xml_real(-5.0), "-5.0");
        assert_eq!(xml_real(1e-300), "1e-300");
        assert_eq!(xml_real(f64::NEG_INFINITY), "-INF");
    }
}
