#![cfg_attr(freestanding, no_std, no_main, no_builtins)]
#![deny(unsafe_code, unsafe_op_in_unsafe_fn)]
#![warn(missing_docs)]
#![doc = include_str!("../../README.md")]

/// The controller this image runs: every kind the host may name in `Hello`.
type Board = firmware::controllers::AnyController;

include!("../board.rs");
