//! Reads `.rrd` / `.rbl` files back with rerun's own decoder, for the tests.

use rerun::external::re_log_types::{BlueprintActivationCommand, LogMsg, StoreKind};
use rerun::external::re_types_core::{Component, ComponentIdentifier};
use rerun::log::Chunk;
use std::collections::BTreeMap;

/// Everything in a file, split by store kind.
pub struct Contents {
    pub recording: Vec<Chunk>,
    pub blueprint: Vec<Chunk>,
    pub activations: Vec<BlueprintActivationCommand>,
    pub messages: Vec<LogMsg>,
}

/// Everything in a file, read with odolab's own reader; panics unless every message decodes.
pub fn read(path: &std::path::Path) -> Contents {
    let m = odolab::recording::read_messages(path)
        .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
    if let Some(e) = m.cut_short {
        panic!("{}: {e}", path.display());
    }
    from_messages(m.messages)
}

pub fn from_messages(messages: Vec<LogMsg>) -> Contents {
    let mut c = Contents {
        recording: vec![],
        blueprint: vec![],
        activations: vec![],
        messages: messages.clone(),
    };
    for msg in messages {
        match msg {
            LogMsg::ArrowMsg(store, arrow) => {
                let chunk = Chunk::from_arrow_msg(&arrow).expect("a valid chunk");
                match store.kind() {
                    StoreKind::Recording => c.recording.push(chunk),
                    StoreKind::Blueprint => c.blueprint.push(chunk),
                }
            }
            LogMsg::BlueprintActivationCommand(cmd) => c.activations.push(cmd),
            LogMsg::SetStoreInfo(_) => {}
        }
    }
    c
}

/// Whether a chunk holds nothing but label places: the `Points2D` positions logged every few
/// steps on a marker's own entity (`world/<track>/pose`), which are not the marker's rows.
pub fn is_label_places(c: &Chunk) -> bool {
    let label = rerun::Points2D::descriptor_positions().component;
    c.components().iter().all(|(id, _)| *id == label)
}

/// Rows of label places per entity path (see [`is_label_places`]).
pub fn label_rows_per_entity(chunks: &[Chunk]) -> BTreeMap<String, usize> {
    let mut rows = BTreeMap::new();
    for c in chunks
        .iter()
        .filter(|c| !c.is_static() && is_label_places(c))
    {
        *rows.entry(c.entity_path().to_string()).or_default() += c.num_rows();
    }
    rows
}

/// Temporal rows per entity path (static rows and label places not counted).
pub fn rows_per_entity(chunks: &[Chunk]) -> BTreeMap<String, usize> {
    let mut rows = BTreeMap::new();
    for c in chunks
        .iter()
        .filter(|c| !c.is_static() && !is_label_places(c))
    {
        *rows.entry(c.entity_path().to_string()).or_default() += c.num_rows();
    }
    rows
}

/// `(step, values)` of one component of one entity, sorted by step.
pub fn by_step<C: Component + Clone>(
    chunks: &[Chunk],
    entity: &str,
    component: ComponentIdentifier,
) -> Vec<(i64, Vec<C>)> {
    let entity = format!("/{}", entity.trim_start_matches('/'));
    let mut out = Vec::new();
    for c in chunks
        .iter()
        .filter(|c| !c.is_static() && c.entity_path().to_string() == entity)
    {
        let steps = c
            .iter_component_indices("step".into(), component)
            .map(|(t, _)| t.as_i64());
        let values = c.iter_component::<C>(component).map(|v| v.to_vec());
        out.extend(steps.zip(values));
    }
    out.sort_by_key(|(s, _)| *s);
    out
}

/// Static values of one component of one entity (the last logged).
pub fn static_value<C: Component + Clone>(
    chunks: &[Chunk],
    entity: &str,
    component: ComponentIdentifier,
) -> Option<Vec<C>> {
    let entity = format!("/{}", entity.trim_start_matches('/'));
    chunks
        .iter()
        .filter(|c| c.is_static() && c.entity_path().to_string() == entity)
        .filter_map(|c| c.iter_component::<C>(component).last().map(|v| v.to_vec()))
        .next_back()
}

/// Every value of one component in some chunks (one entity's, from [`blueprint_entities`]).
pub fn values<C: Component + Clone>(chunks: &[&Chunk], component: ComponentIdentifier) -> Vec<C> {
    chunks
        .iter()
        .flat_map(|c| {
            c.iter_component::<C>(component)
                .flat_map(|v| v.to_vec())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The blueprint rows of one entity path prefix: path → chunks.
pub fn blueprint_entities(chunks: &[Chunk]) -> BTreeMap<String, Vec<&Chunk>> {
    let mut m: BTreeMap<String, Vec<&Chunk>> = BTreeMap::new();
    for c in chunks {
        m.entry(c.entity_path().to_string()).or_default().push(c);
    }
    m
}

/// A canonical text form of a blueprint: every entity path, component and value, without the
/// row ids and chunk ids that differ between two writes of the same layout.
pub fn canonical(chunks: &[Chunk]) -> Vec<String> {
    let mut lines = Vec::new();
    for c in chunks {
        let timelines: BTreeMap<String, Vec<i64>> = c
            .timelines()
            .iter()
            .map(|(name, col)| (name.to_string(), col.times_raw().to_vec()))
            .collect();
        for (id, column) in c.components().iter() {
            lines.push(format!(
                "{} {:?} {id:?} {:?}",
                c.entity_path(),
                timelines,
                column.list_array
            ));
        }
    }
    lines.sort();
    lines
}

/// The recording holds the first sample and every one of `steps` steps, for every per-step
/// entity: nothing acquired was lost.
pub fn assert_every_step_kept(path: &std::path::Path, steps: u64) {
    let rows = rows_per_entity(&read(path).recording);
    for entity in odolab::viz::paths::per_step_entities() {
        assert_eq!(
            rows.get(&format!("/{entity}")),
            Some(&(steps as usize + 1)),
            "{entity}: {rows:?}"
        );
    }
}

/// One entity's rows: (step, each value's bits).
pub type Rows = Vec<(i64, Vec<u64>)>;

/// Every scalar entity logged per step (the plots, E3 − E2, the continuous yaw with its 3σ band,
/// the live metrics, the raw measurements) and the run's state (logged when it changes), each
/// value as its bits, by step: for bit-for-bit comparisons.
pub fn scalar_bits(path: &std::path::Path) -> Vec<(String, Rows)> {
    use odolab::viz::paths;
    let chunks = read(path).recording;
    let entities = paths::Series::ALL.iter().map(|s| s.path()).chain([
        paths::OFFSET,
        paths::APE_NOW,
        paths::RPE_RUNNING,
        paths::RAW_SAMPLE,
        paths::RAW_RUN,
        paths::YAW_UNWRAPPED,
    ]);
    entities
        .map(|e| {
            let rows = by_step::<rerun::components::Scalar>(
                &chunks,
                e,
                rerun::Scalars::descriptor_scalars().component,
            )
            .into_iter()
            .map(|(step, v)| (step, v.iter().map(|s| s.0.0.to_bits()).collect()))
            .collect();
            (e.to_owned(), rows)
        })
        .collect()
}
