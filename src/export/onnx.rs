//! The ONNX form: the MLP alone as `Gemm, Tanh, Gemm, Tanh` (opset 13), one float32 input
//! `inputs [batch, 4N]` and one output `y [batch, 2]`; the input table, the normalisations and
//! the motion clamps go in `metadata_props`, since the model computes only the forward pass.
//!
//! The few ONNX messages it needs are declared below with prost's derive, with the field numbers
//! of onnx/onnx.proto (ONNX 1.8, IR version 7), so no protoc runs at build time. Only the fields
//! written here are declared: a reader skips none of what it needs.

use std::path::{Path, PathBuf};

use prost::Message;

use super::{input_table, Controller};
use crate::atomic::write_atomic_with;
use crate::error::{Error, Result};
use crate::sim::MlpLayout;

/// IR version 7 is the one of opset 13 (ONNX 1.8).
const IR_VERSION: i64 = 7;
/// The operator set the graph uses.
const OPSET: i64 = 13;
/// `TensorProto.DataType.FLOAT`.
const FLOAT: i32 = 1;
/// `AttributeProto.AttributeType.INT`.
const ATTRIBUTE_INT: i32 = 2;
/// Name of the model's input.
pub(crate) const INPUT_NAME: &str = "inputs";
/// Name of the model's output.
pub(crate) const OUTPUT_NAME: &str = "y";

#[derive(Clone, PartialEq, Message)]
struct ModelProto {
    #[prost(int64, tag = "1")]
    ir_version: i64,
    #[prost(string, tag = "2")]
    producer_name: String,
    #[prost(string, tag = "3")]
    producer_version: String,
    #[prost(string, tag = "6")]
    doc_string: String,
    #[prost(message, optional, tag = "7")]
    graph: Option<GraphProto>,
    #[prost(message, repeated, tag = "8")]
    opset_import: Vec<OperatorSetIdProto>,
    #[prost(message, repeated, tag = "14")]
    metadata_props: Vec<StringStringEntryProto>,
}

#[derive(Clone, PartialEq, Message)]
struct OperatorSetIdProto {
    #[prost(string, tag = "1")]
    domain: String,
    #[prost(int64, tag = "2")]
    version: i64,
}

#[derive(Clone, PartialEq, Message)]
struct StringStringEntryProto {
    #[prost(string, tag = "1")]
    key: String,
    #[prost(string, tag = "2")]
    value: String,
}

#[derive(Clone, PartialEq, Message)]
struct GraphProto {
    #[prost(message, repeated, tag = "1")]
    node: Vec<NodeProto>,
    #[prost(string, tag = "2")]
    name: String,
    #[prost(message, repeated, tag = "5")]
    initializer: Vec<TensorProto>,
    #[prost(string, tag = "10")]
    doc_string: String,
    #[prost(message, repeated, tag = "11")]
    input: Vec<ValueInfoProto>,
    #[prost(message, repeated, tag = "12")]
    output: Vec<ValueInfoProto>,
}

#[derive(Clone, PartialEq, Message)]
struct NodeProto {
    #[prost(string, repeated, tag = "1")]
    input: Vec<String>,
    #[prost(string, repeated, tag = "2")]
    output: Vec<String>,
    #[prost(string, tag = "3")]
    name: String,
    #[prost(string, tag = "4")]
    op_type: String,
    #[prost(message, repeated, tag = "5")]
    attribute: Vec<AttributeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct AttributeProto {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(int64, tag = "3")]
    i: i64,
    #[prost(int32, tag = "20")]
    r#type: i32,
}

#[derive(Clone, PartialEq, Message)]
struct TensorProto {
    #[prost(int64, repeated, tag = "1")]
    dims: Vec<i64>,
    #[prost(int32, tag = "2")]
    data_type: i32,
    #[prost(float, repeated, tag = "4")]
    float_data: Vec<f32>,
    #[prost(string, tag = "8")]
    name: String,
}

#[derive(Clone, PartialEq, Message)]
struct ValueInfoProto {
    #[prost(string, tag = "1")]
    name: String,
    #[prost(message, optional, tag = "2")]
    r#type: Option<TypeProto>,
    #[prost(string, tag = "3")]
    doc_string: String,
}

/// `TypeProto` with its `tensor_type` member of the `value` oneof (the only one used here).
#[derive(Clone, PartialEq, Message)]
struct TypeProto {
    #[prost(message, optional, tag = "1")]
    tensor_type: Option<TensorTypeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct TensorTypeProto {
    #[prost(int32, tag = "1")]
    elem_type: i32,
    #[prost(message, optional, tag = "2")]
    shape: Option<TensorShapeProto>,
}

#[derive(Clone, PartialEq, Message)]
struct TensorShapeProto {
    #[prost(message, repeated, tag = "1")]
    dim: Vec<Dimension>,
}

/// `TensorShapeProto.Dimension`: the `value` oneof as two optional members, one of them set.
#[derive(Clone, PartialEq, Message)]
struct Dimension {
    #[prost(int64, optional, tag = "1")]
    dim_value: Option<i64>,
    #[prost(string, optional, tag = "2")]
    dim_param: Option<String>,
}

fn tensor(name: &str, dims: &[usize], values: Vec<f32>) -> TensorProto {
    TensorProto {
        dims: dims.iter().map(|&d| d as i64).collect(),
        data_type: FLOAT,
        float_data: values,
        name: name.into(),
    }
}

fn node(op: &str, name: &str, inputs: &[&str], output: &str, trans_b: bool) -> NodeProto {
    NodeProto {
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: vec![output.into()],
        name: name.into(),
        op_type: op.into(),
        attribute: if trans_b {
            vec![AttributeProto { name: "transB".into(), i: 1, r#type: ATTRIBUTE_INT }]
        } else {
            Vec::new()
        },
    }
}

fn value_info(name: &str, width: usize, doc: &str) -> ValueInfoProto {
    let dims = vec![
        Dimension { dim_value: None, dim_param: Some("batch".into()) },
        Dimension { dim_value: Some(width as i64), dim_param: None },
    ];
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            tensor_type: Some(TensorTypeProto {
                elem_type: FLOAT,
                shape: Some(TensorShapeProto { dim: dims }),
            }),
        }),
        doc_string: doc.into(),
    }
}

/// The serialised model.
pub(super) fn model_bytes(c: &Controller) -> Vec<u8> {
    // The tensors are row-major like the genome: each is one slice of it.
    let layout = c.mlp().layout();
    let (inputs, hidden, outputs) = (layout.inputs(), layout.hidden(), MlpLayout::OUTPUTS);
    let weights = |from: usize, to: usize| -> Vec<f32> {
        c.genome[from..to].iter().map(|&v| v as f32).collect()
    };
    let w1 = weights(layout.w1_offset(), layout.b1_offset());
    let b1 = weights(layout.b1_offset(), layout.w2_offset());
    let w2 = weights(layout.w2_offset(), layout.b2_offset());
    let b2 = weights(layout.b2_offset(), layout.genome_len());
    let graph = GraphProto {
        node: vec![
            node("Gemm", "hidden_sum", &[INPUT_NAME, "W1", "b1"], "hidden_sum", true),
            node("Tanh", "hidden", &["hidden_sum"], "hidden", false),
            node("Gemm", "output_sum", &["hidden", "W2", "b2"], "output_sum", true),
            node("Tanh", "y", &["output_sum"], OUTPUT_NAME, false),
        ],
        name: "shoal_controller".into(),
        initializer: vec![
            tensor("W1", &[hidden, inputs], w1),
            tensor("b1", &[hidden], b1),
            tensor("W2", &[outputs, hidden], w2),
            tensor("b2", &[outputs], b2),
        ],
        doc_string: "y = tanh(W2 tanh(W1 x + b1) + b2) (docs/model.md section 5)".into(),
        input: vec![value_info(
            INPUT_NAME,
            inputs,
            "the 4N normalised inputs of docs/model.md section 5, one agent a row (metadata \
             input_layout)",
        )],
        output: vec![value_info(
            OUTPUT_NAME,
            outputs,
            "(y1, y2) in [-1, 1]: speed and angular-speed changes in units of dv_max and \
             domega_max (metadata motion)",
        )],
    };
    let model = ModelProto {
        ir_version: IR_VERSION,
        producer_name: "shoal".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        doc_string: format!("A calibrated shoal controller from {}", c.source),
        graph: Some(graph),
        opset_import: vec![OperatorSetIdProto { domain: String::new(), version: OPSET }],
        metadata_props: metadata(c)
            .into_iter()
            .map(|(key, value)| StringStringEntryProto { key, value })
            .collect(),
    };
    model.encode_to_vec()
}

/// The `metadata_props`: what the forward pass alone does not say.
fn metadata(c: &Controller) -> Vec<(String, String)> {
    let s = &c.sim;
    let layout: Vec<String> = input_table(s, c.sim.arena())
        .iter()
        .map(|r| format!("{}: {} / {} ({})", r.index, r.quantity, r.normalised_by, r.divisor))
        .collect();
    let normalisations = serde_json::json!({
        "v_max": s.v_max,
        "omega_max": s.omega_max,
        "arena_diagonal": c.sim.arena().diagonal(),
        "half_min_side": c.sim.arena().half_min_side(),
        "pi": std::f64::consts::PI,
    });
    let clamps = serde_json::json!({
        "v_max": s.v_max, "dv_max": s.dv_max, "omega_max": s.omega_max,
        "domega_max": s.domega_max, "fps": c.sim.fps(), "dt": 1.0 / c.sim.fps(),
    });
    vec![
        ("agents".into(), s.agents.to_string()),
        ("input_layout".into(), layout.join("\n")),
        ("neighbour_order".into(), "by increasing distance, ties by index".into()),
        ("normalisations".into(), normalisations.to_string()),
        ("motion_clamps".into(), clamps.to_string()),
        (
            "motion".into(),
            "v' = clamp(v + y1 dv_max, 0, v_max); omega' = clamp(omega + y2 domega_max, \
             -omega_max, omega_max); theta' = wrap(theta + omega' dt); p' = p + v' dt (cos \
             theta', sin theta'), clamped into the arena"
                .into(),
        ),
        ("arena".into(), format!("{} x {} m", c.sim.arena().width, c.sim.arena().height)),
        ("units".into(), "metres, seconds, radians".into()),
        ("s_min".into(), c.s_min.to_string()),
    ]
}

/// Writes `dir/shoal_controller.onnx`.
pub(super) fn write(c: &Controller, dir: &Path) -> Result<PathBuf> {
    let path = dir.join("shoal_controller.onnx");
    let bytes = model_bytes(c);
    write_atomic_with(&path, |w| w.write_all(&bytes).map_err(|e| Error::io(&path, e)))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::trial::Arena;
    use crate::sim::tests::paper_settings;

    #[test]
    fn model_decodes_with_four_nodes_and_the_weights() {
        let genome: Vec<f64> = (0..232).map(|k| k as f64 / 232.0).collect();
        let arena = Arena { width: 1.0, height: 1.0 };
        let c = Controller::new(genome, paper_settings().check(arena, 15.0).unwrap(), 0.001, "t")
            .unwrap();
        let model = ModelProto::decode(model_bytes(&c).as_slice()).unwrap();
        let graph = model.graph.unwrap();
        let ops: Vec<&str> = graph.node.iter().map(|n| n.op_type.as_str()).collect();
        assert_eq!(ops, ["Gemm", "Tanh", "Gemm", "Tanh"]);
        assert_eq!(model.opset_import[0].version, 13);
        assert_eq!(graph.initializer[0].dims, [10, 20]);
        assert_eq!(graph.initializer[0].float_data[21], (21.0 / 232.0) as f32);
        assert_eq!(
            graph.initializer[3].float_data,
            [230.0 / 232.0, 231.0 / 232.0].map(|v: f64| v as f32)
        );
        assert!(model.metadata_props.iter().any(|p| p.key == "input_layout"));
    }
}
