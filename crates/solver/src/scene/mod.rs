//! Scenes (docs/design.md §4): the raw JSON form ([`Scene`], serde with `deny_unknown_fields`)
//! and the checked form ([`ValidScene`]) the solver runs on. The solver never sees raw input.
//!
//! Names in a scene that refer to exact solutions (a `prescribed` face, a body-force field,
//! initial fields) are resolved by a [`Resolver`] supplied by the caller (mpfv-verify, or a
//! [`FieldMap`] of closures in the Rust API): mpfv-solver itself knows no solutions.
//!
//! The module in parts: [`input`] the serde form, [`options`] the scheme options with their
//! documented defaults, [`preset`] the presets and the scheme as a scene writes it, [`parse`] reading JSON with errors that name the path, [`resolve`] named
//! fields, [`valid`] the checks and the checked form.

use std::collections::BTreeMap;
use std::sync::Arc;

use nalgebra::{Matrix3, SVector};
use serde::{Deserialize, Serialize};

use crate::material::{Material, MaterialModel};

mod checks;
mod expression;
pub mod input;
pub mod options;
pub mod parse;
pub mod preset;
pub mod resolve;
pub mod valid;

pub use input::*;
pub use options::*;
pub use parse::*;
pub use preset::*;
pub use resolve::*;
pub use valid::*;
