#![cfg_attr(freestanding, no_std, no_main, no_builtins)]
#![deny(unsafe_code, unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]
//! The freestanding image of one controller kind, `merge-v2` (see firmware/image/README.md).

/// The controller this image runs.
type Board = firmware::controllers::MergeV2;

include!("../board.rs");
