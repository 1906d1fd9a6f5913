//! What makes a checkpoint's sequence the same one on `--resume`: its reading options, its
//! camera, a fingerprint of its frame list, and for every frame already done a fingerprint of
//! its files (kept in the frame's journal entry, `input_fingerprint`): the depth image or
//! cloud, the mask, and the colour image when colour is read.

use super::ReadSettings;
use crate::fit::FrameSummary;
use crate::io::sequence::Sequence;
use serde::{Deserialize, Serialize};

/// The sequence part of a checkpoint (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct SequenceIdentity {
    read: ReadSettings,
    intrinsics: Option<crate::io::intrinsics::Intrinsics>,
    /// Fingerprint of the frames' file paths relative to the sequence folder, in order.
    frame_list: String,
}

impl SequenceIdentity {
    /// The identity of an opened sequence.
    pub(super) fn of(seq: &Sequence) -> SequenceIdentity {
        let mut list = String::new();
        for f in &seq.frames {
            for p in std::iter::once(&f.path).chain(&f.mask).chain(&f.color) {
                let rel = p.strip_prefix(&seq.root).unwrap_or(p);
                list.push_str(&rel.to_string_lossy());
                list.push('\n');
            }
        }
        SequenceIdentity {
            read: ReadSettings::from(&seq.options),
            intrinsics: seq.intrinsics,
            frame_list: format!(
                "{:016x}",
                crate::io::fingerprint::hash_bytes(list.as_bytes())
            ),
        }
    }
}

/// The fingerprint of frame `k`'s input files; `None` when they cannot be read.
pub(super) fn frame_fingerprint(seq: &Sequence, k: usize) -> Option<String> {
    let f = &seq.frames[k];
    let mut paths = vec![f.path.as_path()];
    paths.extend(f.mask.as_deref());
    paths.extend(f.color.as_deref());
    crate::io::fingerprint::fingerprint_files(&paths).ok()
}

/// Checks the reading options and the camera against the checkpoint's; the error says what
/// differs. A checkpoint without an identity (an older drape's) is refused.
pub(super) fn check_sequence(
    saved: Option<&SequenceIdentity>,
    seq: &Sequence,
) -> Result<(), String> {
    let now = SequenceIdentity::of(seq);
    let Some(then) = saved else {
        return Err(
            "the checkpoint has no fingerprint of its sequence (written by an older drape)".into(),
        );
    };
    if then.read != now.read {
        return Err(format!(
            "the reading options differ from the interrupted run's (then {}, now {})",
            serde_json::to_string(&then.read).unwrap_or_default(),
            serde_json::to_string(&now.read).unwrap_or_default()
        ));
    }
    if then.intrinsics != now.intrinsics {
        return Err(format!(
            "intrinsics.json differs from the interrupted run's (then {:?}, now {:?})",
            then.intrinsics, now.intrinsics
        ));
    }
    Ok(())
}

/// Checks the frames already done (`done`, the journal's entries) against the sequence's files,
/// then the whole frame list; the error names the first frame that differs.
pub(super) fn check_done(
    saved: &SequenceIdentity,
    done: &[FrameSummary],
    seq: &Sequence,
) -> Result<(), String> {
    for (k, entry) in done.iter().enumerate() {
        let src = &seq.frames[k];
        if entry.name != src.name {
            return Err(format!(
                "frame {k} of the sequence is {}, the interrupted run's frame {k} was {}: \
                 another frame list",
                src.path.display(),
                entry.name
            ));
        }
        if entry.input_fingerprint != frame_fingerprint(seq, k) {
            return Err(format!(
                "frame {k} ({}) is not the file the interrupted run fitted (its bytes differ)",
                src.path.display()
            ));
        }
    }
    if saved.frame_list != SequenceIdentity::of(seq).frame_list {
        return Err(
            "the sequence's frame list differs from the interrupted run's (file names or masks \
             of frames not yet done)"
                .into(),
        );
    }
    Ok(())
}
