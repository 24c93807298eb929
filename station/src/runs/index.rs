//! The index beside the recordings: each file's entry with the size and modification time it
//! was read at. An entry is used only while both still match; anything else is read again.
//! The index is written whole to a temporary file and renamed over the old one, so a crash
//! leaves the old index or the new, never half of one; one that cannot be read is rebuilt.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{RunEntry, entry_of};

/// The index's file name in the recordings folder.
pub const INDEX_NAME: &str = ".groundstation-runs.json";

/// Bumped when an entry's shape changes: an index of another version is rebuilt.
const VERSION: u32 = 2;

#[derive(Debug, Default, Serialize, Deserialize)]
struct Index {
    version: u32,
    files: BTreeMap<String, Kept>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Kept {
    size: u64,
    modified_ns: u128,
    entry: RunEntry,
}

/// What became of the index this time: how many entries were read again, and whether it
/// could be written (a read-only folder still lists, from the files themselves).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IndexNote {
    pub path: PathBuf,
    pub reused: usize,
    pub read_again: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub not_written: Option<String>,
}

fn stamp(path: &Path) -> Option<(u64, u128)> {
    let m = std::fs::metadata(path).ok()?;
    let modified = m.modified().ok()?.duration_since(std::time::UNIX_EPOCH).ok()?.as_nanos();
    Some((m.len(), modified))
}

fn load(path: &Path) -> Index {
    std::fs::read(path)
        .ok()
        .and_then(|b| serde_json::from_slice::<Index>(&b).ok())
        .filter(|i| i.version == VERSION)
        .unwrap_or_default()
}

fn save(path: &Path, index: &Index) -> Result<(), String> {
    let tmp = path.with_extension("json.tmp");
    let bytes = serde_json::to_vec(index).map_err(|e| e.to_string())?;
    std::fs::write(&tmp, bytes).map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path).map_err(|e| format!("cannot replace {}: {e}", path.display()))
}

/// The entries of `files` (in `dir`), from the index where it still holds them; where any
/// entry was read again or a file went, the index is written again with exactly these files.
pub fn through(dir: &Path, files: &[PathBuf]) -> (Vec<RunEntry>, IndexNote) {
    let path = dir.join(INDEX_NAME);
    let old = load(&path);
    let mut new = Index { version: VERSION, files: BTreeMap::new() };
    let (mut reused, mut read_again) = (0, 0);
    let mut out = Vec::new();
    for f in files {
        let name = f.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let now = stamp(f);
        let entry = match (old.files.get(&name), now) {
            (Some(k), Some((size, modified_ns))) if k.size == size && k.modified_ns == modified_ns => {
                reused += 1;
                k.entry.clone()
            }
            _ => {
                read_again += 1;
                entry_of(f)
            }
        };
        if let Some((size, modified_ns)) = now {
            new.files.insert(name, Kept { size, modified_ns, entry: entry.clone() });
        }
        out.push(entry);
    }
    // Rewritten only when something changed: a listing of an unchanged folder writes nothing.
    let unchanged = read_again == 0 && old.files.len() == new.files.len();
    let not_written = if unchanged { None } else { save(&path, &new).err() };
    (out, IndexNote { path, reused, read_again, not_written })
}
