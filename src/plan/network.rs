//! `layout` names and the custom network of `[[model.elements]]` with its own parameters
//! (`[model.params]`), checked.

use super::values::key_err;
use super::OwnParam;
use crate::error::Result;
use crate::model::{Layout, Param, Quantity};

/// `custom`: whether the spec defines `[[model.elements]]` (then "custom" is a layout too).
pub(super) fn parse_layout(key: &str, s: &str, custom: bool) -> Result<String> {
    if Layout::preset(s).is_some() || (custom && s == "custom") {
        Ok(s.to_string())
    } else if s == "custom" {
        Err(key_err(
            key,
            "\"custom\" needs the network: add [[model.elements]] entries { kind, from, to, value }",
        ))
    } else {
        Err(key_err(
            key,
            format!(
                "unknown layout {s:?}; expected one of {}, or \"custom\" with [[model.elements]]",
                Layout::PRESETS.join(", ")
            ),
        ))
    }
}

/// The network of `[[model.elements]]`, checked: named nodes (`s`, `u` the masses, `road`),
/// element kinds, parameter names, and the structure ([`Layout::check`]).
pub(super) fn custom_layout(
    elements: &[crate::spec::ElementSpec],
    params: &std::collections::BTreeMap<String, f64>,
) -> Result<(Option<Layout>, Vec<OwnParam>)> {
    use crate::model::{Element, ElementKind, Terminal, OWN_BASE, OWN_SLOTS};
    if elements.is_empty() {
        if let Some(name) = params.keys().next() {
            return Err(key_err(
                &format!("model.params.{name}"),
                "own parameters name values of a custom network: add [[model.elements]] that read it",
            ));
        }
        return Ok((None, vec![]));
    }
    let reserved = [
        "point", "layout", "law", "sensor", "height", "duration", "status",
    ];
    for name in params.keys() {
        if Param::from_name(name).is_some() || reserved.contains(&name.as_str()) {
            return Err(key_err(
                &format!("model.params.{name}"),
                "the name is taken by a model parameter or a column; choose another",
            ));
        }
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(key_err(
                &format!("model.params.{name}"),
                "a parameter name is letters, digits and '_'",
            ));
        }
    }
    if params.len() > OWN_SLOTS {
        return Err(key_err(
            "model.params",
            format!("at most {OWN_SLOTS} own parameters, got {}", params.len()),
        ));
    }
    let own_names: Vec<&String> = params.keys().collect();
    let mut own_kind: Vec<Option<ElementKind>> = vec![None; own_names.len()];
    let mut nodes: Vec<String> = vec!["s".into(), "u".into()];
    let mut out = vec![];
    for (k, e) in elements.iter().enumerate() {
        let key = |f: &str| format!("model.elements[{k}].{f}");
        let kind = match e.kind.as_str() {
            "spring" => ElementKind::Spring,
            "damper" => ElementKind::Damper,
            "inerter" => ElementKind::Inerter,
            other => {
                return Err(key_err(
                    &key("kind"),
                    format!("{other:?} is not \"spring\", \"damper\" or \"inerter\""),
                ))
            }
        };
        let mut terminal = |f: &str, name: &str| -> Result<Terminal> {
            if name == "road" {
                return Ok(Terminal::Road);
            }
            if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                return Err(key_err(
                    &key(f),
                    format!("{name:?} is not a node name (letters, digits, '_')"),
                ));
            }
            if let Some(i) = nodes.iter().position(|n| n == name) {
                return Ok(Terminal::Node(i));
            }
            nodes.push(name.to_string());
            Ok(Terminal::Node(nodes.len() - 1))
        };
        let from = terminal("from", &e.from)?;
        let to = terminal("to", &e.to)?;
        if from == to {
            return Err(key_err(
                &key("to"),
                format!("the element joins {} to itself", e.from),
            ));
        }
        let value = match Param::from_name(&e.value) {
            Some(p) => p.index(),
            None => {
                let k = own_names.iter().position(|n| **n == e.value).ok_or_else(|| {
                    let names: Vec<&str> = Param::ALL.iter().map(|p| p.name()).collect();
                    key_err(
                        &key("value"),
                        format!(
                            "unknown parameter {:?}; a value names one of {}, or an own parameter given in [model.params]",
                            e.value,
                            names.join(", ")
                        ),
                    )
                })?;
                match own_kind[k] {
                    Some(other) if other != kind => {
                        return Err(key_err(
                            &key("value"),
                            format!(
                                "{:?} is already the value of a {other:?}; one parameter measures one thing",
                                e.value
                            ),
                        ))
                    }
                    _ => own_kind[k] = Some(kind),
                }
                OWN_BASE + k
            }
        };
        out.push(Element {
            kind,
            from,
            to,
            value,
        });
    }
    let layout = Layout {
        name: "custom".into(),
        nodes,
        masses: vec![
            (crate::model::NODE_S, Param::Ms),
            (crate::model::NODE_U, Param::Mu),
        ],
        elements: out,
    };
    layout
        .check()
        .map_err(|e| key_err("model.elements", e.to_string()))?;
    let mut own = vec![];
    for (name, kind) in own_names.iter().zip(own_kind) {
        let quantity = match kind {
            Some(ElementKind::Spring) => Quantity::Stiffness,
            Some(ElementKind::Damper) => Quantity::Damping,
            Some(ElementKind::Inerter) => Quantity::Inertance,
            None => return Err(key_err(
                &format!("model.params.{name}"),
                "no element of the network reads it; name it as an element's value or remove it",
            )),
        };
        own.push(OwnParam {
            name: name.to_string(),
            quantity,
        });
    }
    Ok((Some(layout), own))
}
