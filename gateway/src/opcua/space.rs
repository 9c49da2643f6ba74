//! Builds the address space under `Objects/ScraperConveyor` from [`super::nodes`] and
//! [`super::methods`]: folders, AnalogItemType variables with their EngineeringUnits and
//! EURange properties, the other variables, and the methods with their arguments.

use super::methods::Method;
use super::nodes::{Kind, Unit, Var, folders, vars};
use opcua::server::address_space::{
    AccessLevel, AddressSpace, MethodBuilder, ObjectBuilder, VariableBuilder,
};
use opcua::types::{
    Argument, DataTypeId, EUInformation, ExtensionObject, LocalizedText, NodeId, ObjectId, ObjectTypeId,
    QualifiedName, Range, UAString, VariableTypeId, Variant,
};

/// The namespace of UNECE unit codes (OPC 10000-8).
pub const UNECE_NAMESPACE: &str = "http://www.opcfoundation.org/UA/units/un/cefact";
/// Smallest sampling interval a variable offers, ms.
pub const MIN_SAMPLING_MS: f64 = 10.0;

/// The node id of `ScraperConveyor`.
pub fn root_id(ns: u16) -> NodeId {
    NodeId::new(ns, super::ROOT)
}

fn folder_id(ns: u16, path: &str) -> NodeId {
    if path.is_empty() {
        root_id(ns)
    } else {
        NodeId::new(ns, format!("{}.{}", super::ROOT, path.replace('/', ".")))
    }
}

/// The node id of a method.
pub fn method_id(ns: u16, m: Method) -> NodeId {
    NodeId::new(ns, format!("{}.{}", super::ROOT, m.name()))
}

/// The node id of a variable.
pub fn var_id(ns: u16, v: &Var) -> NodeId {
    NodeId::new(ns, v.id())
}

fn eu_information(u: Unit) -> EUInformation {
    EUInformation {
        namespace_uri: UAString::from(UNECE_NAMESPACE),
        unit_id: u.unit_id(),
        display_name: LocalizedText::new("", u.symbol),
        description: LocalizedText::new("", u.description),
    }
}

/// Adds every node to `space` in namespace `ns`. Fault methods are executable only when
/// `allow_faults`.
pub fn build(space: &mut AddressSpace, ns: u16, allow_faults: bool) {
    let q = |name: &str| QualifiedName::new(ns, name);
    ObjectBuilder::new(&root_id(ns), q(super::ROOT), super::ROOT)
        .description("the simulated longwall scraper conveyor")
        .organized_by(ObjectId::ObjectsFolder)
        .has_type_definition(ObjectTypeId::BaseObjectType)
        .insert(space);
    for (path, parent) in folders() {
        let name = path.rsplit('/').next().unwrap_or(&path).to_owned();
        ObjectBuilder::new(&folder_id(ns, &path), q(&name), name.as_str())
            .is_folder()
            .organized_by(folder_id(ns, &parent))
            .insert(space);
    }
    for v in vars() {
        add_var(space, ns, v);
    }
    for m in Method::ALL {
        let id = method_id(ns, m);
        let args = |list: &[(&str, DataTypeId)]| -> Vec<Argument> {
            list.iter().map(|(n, t)| (*n, *t).into()).collect()
        };
        let mut b = MethodBuilder::new(&id, q(m.name()), m.name())
            .description(m.description())
            .component_of(root_id(ns))
            .executable(!m.is_fault() || allow_faults)
            .user_executable(!m.is_fault() || allow_faults)
            .output_args(
                space,
                &NodeId::new(ns, format!("{}.{}.OutputArguments", super::ROOT, m.name())),
                &args(&[("tick", DataTypeId::UInt64)]),
            );
        if !m.inputs().is_empty() {
            b = b.input_args(
                space,
                &NodeId::new(ns, format!("{}.{}.InputArguments", super::ROOT, m.name())),
                &args(m.inputs()),
            );
        }
        b.insert(space);
    }
}

fn add_var(space: &mut AddressSpace, ns: u16, v: &Var) {
    let id = var_id(ns, v);
    let (data_type, initial): (DataTypeId, Variant) = match v.kind {
        Kind::Analog { .. } => (DataTypeId::Double, Variant::Double(0.0)),
        Kind::Double => (DataTypeId::Double, Variant::Double(0.0)),
        Kind::Boolean => (DataTypeId::Boolean, Variant::Boolean(false)),
        Kind::UInt32 => (DataTypeId::UInt32, Variant::UInt32(0)),
        Kind::UInt64 => (DataTypeId::UInt64, Variant::UInt64(0)),
        Kind::String => (DataTypeId::String, Variant::from("")),
    };
    let access = if v.write.is_some() {
        AccessLevel::CURRENT_READ | AccessLevel::CURRENT_WRITE
    } else {
        AccessLevel::CURRENT_READ
    };
    let type_definition = if matches!(v.kind, Kind::Analog { .. }) {
        VariableTypeId::AnalogItemType
    } else {
        VariableTypeId::BaseDataVariableType
    };
    VariableBuilder::new(&id, QualifiedName::new(ns, &v.name), v.name.as_str())
        .description(v.description.as_str())
        .data_type(data_type)
        .value(initial)
        .access_level(access)
        .user_access_level(access)
        .minimum_sampling_interval(MIN_SAMPLING_MS)
        .has_type_definition(type_definition)
        .component_of(NodeId::new(ns, format!("{}.{}", super::ROOT, v.folder.replace('/', "."))))
        .insert(space);
    if let Kind::Analog { unit, range } = v.kind {
        let prop = |name: &str, data_type: DataTypeId, value: Variant| {
            VariableBuilder::new(
                &NodeId::new(ns, format!("{}.{name}", v.id())),
                QualifiedName::new(0, name),
                name,
            )
            .data_type(data_type)
            .value(value)
            .access_level(AccessLevel::CURRENT_READ)
            .user_access_level(AccessLevel::CURRENT_READ)
            .has_type_definition(VariableTypeId::PropertyType)
            .property_of(id.clone())
        };
        let eu = ExtensionObject::from_message(eu_information(unit));
        prop("EngineeringUnits", DataTypeId::EUInformation, Variant::from(eu)).insert(space);
        let r = ExtensionObject::from_message(Range { low: range.0, high: range.1 });
        prop("EURange", DataTypeId::Range, Variant::from(r)).insert(space);
    }
}
