//! The C API's header against the Rust side: constants, sizes and the declared functions.

use super::*;
use protocol::MAX_FRAME_LEN;

#[test]
fn header_constants_match() {
    let header = include_str!("../include/firmware_shim.h");
    let define = |name: &str| -> usize {
        let line = header.lines().find(|l| l.starts_with(&format!("#define {name} "))).unwrap();
        line.split_whitespace().nth(2).unwrap().parse().unwrap()
    };
    assert_eq!(define("FS_SHIM_SIZE"), FS_SHIM_SIZE);
    assert_eq!(define("FS_MAX_FRAME_LEN"), MAX_FRAME_LEN);
    assert_eq!(define("FS_EVENT_KEY"), usize::from(FS_EVENT_KEY));
    assert_eq!(define("FS_EVENT_STREAM"), usize::from(FS_EVENT_STREAM));
    assert_eq!(define("FS_EVENT_VOLTAGE"), usize::from(FS_EVENT_VOLTAGE));
    assert_eq!(define("FS_EVENT_LINE"), usize::from(FS_EVENT_LINE));
    assert_eq!(define("FS_EVENT_EXCITE"), usize::from(FS_EVENT_EXCITE));
    assert_eq!(size_of::<FsSample>(), 48);
    assert_eq!(size_of::<FsEvent>(), 12);
}

/// The header is written by hand, for its comments on contexts; this keeps it honest:
/// every exported function is declared, and nothing else is.
#[test]
fn header_declares_every_exported_function() {
    let header = include_str!("../include/firmware_shim.h");
    let source = include_str!("ffi.rs");
    let exported: Vec<&str> = source
        .lines()
        .filter_map(|l| l.strip_prefix("pub unsafe extern \"C\" fn "))
        .map(|l| l.split('(').next().unwrap_or_default())
        .collect();
    let declared: Vec<&str> = header
        .lines()
        .filter(|l| {
            !l.starts_with(' ') && !l.starts_with('#') && !l.starts_with("/*") && l.contains("fs_") && l.contains('(')
        })
        .filter_map(|l| l.split('(').next()?.rsplit([' ', '*']).next())
        .collect();
    assert!(exported.len() >= 11, "{exported:?}");
    assert_eq!(exported, declared, "header and ffi.rs declare different functions");
}
