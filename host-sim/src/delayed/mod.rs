//! Delayed-response learning (thesis ch. 9): the scripted teacher,
//! demonstration datasets and their recorder, supervised training of the firmware's
//! own recurrent nets, closed-loop tests through the firmware's delayed controllers,
//! and studies 1 and 2 with their charts and reports. `docs/DELAYED.md` has every
//! decision.

pub mod chart;
pub mod closed_loop;
pub mod dataset;
pub mod experiment;
pub mod job;
pub mod report;
pub mod shards;
pub mod study1;
pub mod study2;
pub mod task;
pub mod teacher;
pub mod train;
