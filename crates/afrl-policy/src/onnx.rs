//! The actor as an ONNX model, written without an ONNX library.
//!
//! Interface, the same as rsl_rl's recurrent ONNX exporter so deploy code written for theirs runs
//! ours: inputs `obs` [batch, num_obs], `h_in` and `c_in` [1, batch, hidden]; outputs `actions`
//! [batch, num_actions], `h_out` and `c_out` [1, batch, hidden]. The LSTM is spelled out in
//! Gemm/Sigmoid/Tanh/Mul/Add (opset 17) rather than the ONNX `LSTM` operator, whose gate order
//! (i, o, f, c) and sequence-major shapes differ from PyTorch's and are a classic source of
//! silently wrong exports; elementary operators leave a runtime nothing to interpret.
//! An MLP actor (no memory) has only `obs` → `actions`.
//!
//! Protobuf is encoded by hand: ONNX needs only a handful of message types, and writing them
//! here keeps the deployment crate free of a protobuf toolchain.

use crate::{Actor, Linear};

/// Key/value pairs stored in the model's `metadata_props` (observation layout, scales, ...).
pub type Metadata = Vec<(String, String)>;

pub const OPSET: i64 = 17;
/// ONNX IR version 8 goes with opset 17.
const IR_VERSION: i64 = 8;

/// Encodes `actor` as an ONNX ModelProto.
pub fn to_onnx(actor: &Actor, metadata: &Metadata) -> Vec<u8> {
    let mut g = Graph::default();
    let batch = Dim::Param("batch");
    g.input("obs", &[batch, Dim::Value(actor.num_obs() as i64)]);
    let mut x = "obs".to_string();
    if let Some(m) = &actor.memory {
        let hsz = m.hidden as i64;
        g.input("h_in", &[Dim::Value(1), batch, Dim::Value(hsz)]);
        g.input("c_in", &[Dim::Value(1), batch, Dim::Value(hsz)]);
        g.init_i64("state_2d", &[2], &[-1, hsz]);
        g.init_i64("state_3d", &[3], &[1, -1, hsz]);
        let h = g.node("Reshape", &["h_in", "state_2d"], "h", vec![]);
        let c = g.node("Reshape", &["c_in", "state_2d"], "c", vec![]);
        // Per gate k (PyTorch order i, f, g, o): x W_ih[k]^T + h W_hh[k]^T + b_ih[k] + b_hh[k].
        let (ni, nh) = (m.inputs, m.hidden);
        let mut gate = Vec::new();
        for (k, name) in ["i", "f", "g", "o"].iter().enumerate() {
            let rows = k * nh..(k + 1) * nh;
            let w_ih = &m.weight_ih[rows.start * ni..rows.end * ni];
            let w_hh = &m.weight_hh[rows.start * nh..rows.end * nh];
            let bias: Vec<f32> = rows.clone().map(|r| m.bias_ih[r] + m.bias_hh[r]).collect();
            g.init_f32(&format!("lstm.w_ih_{name}"), &[nh as i64, ni as i64], w_ih);
            g.init_f32(&format!("lstm.w_hh_{name}"), &[nh as i64, nh as i64], w_hh);
            g.init_f32(&format!("lstm.b_{name}"), &[nh as i64], &bias);
            let from_x = g.node("Gemm", &[&x, &format!("lstm.w_ih_{name}"), &format!("lstm.b_{name}")], &format!("lstm.x_{name}"), vec![Attr::Int("transB", 1)]);
            let from_h = g.node("Gemm", &[&h, &format!("lstm.w_hh_{name}")], &format!("lstm.h_{name}"), vec![Attr::Int("transB", 1)]);
            let pre = g.node("Add", &[&from_x, &from_h], &format!("lstm.pre_{name}"), vec![]);
            let act = if *name == "g" { "Tanh" } else { "Sigmoid" };
            gate.push(g.node(act, &[&pre], &format!("lstm.gate_{name}"), vec![]));
        }
        let kept = g.node("Mul", &[&gate[1], &c], "lstm.f_c", vec![]);
        let fresh = g.node("Mul", &[&gate[0], &gate[2]], "lstm.i_g", vec![]);
        let c_new = g.node("Add", &[&kept, &fresh], "lstm.c_new", vec![]);
        let c_tanh = g.node("Tanh", &[&c_new], "lstm.c_tanh", vec![]);
        let h_new = g.node("Mul", &[&gate[3], &c_tanh], "lstm.h_new", vec![]);
        g.node("Reshape", &[&h_new, "state_3d"], "h_out", vec![]);
        g.node("Reshape", &[&c_new, "state_3d"], "c_out", vec![]);
        x = h_new;
    }
    let last = actor.layers.len() - 1;
    for (k, l) in actor.layers.iter().enumerate() {
        x = linear(&mut g, l, &x, 2 * k, k == last);
        if k != last {
            x = g.node("Elu", &[&x], &format!("actor.{}.elu", 2 * k + 1), vec![Attr::Float("alpha", 1.0)]);
        }
    }
    g.output("actions", &[batch, Dim::Value(actor.num_actions() as i64)]);
    if let Some(m) = &actor.memory {
        let hsz = Dim::Value(m.hidden as i64);
        g.output("h_out", &[Dim::Value(1), batch, hsz]);
        g.output("c_out", &[Dim::Value(1), batch, hsz]);
    }
    model(&g, metadata)
}

fn linear(g: &mut Graph, l: &Linear, x: &str, idx: usize, is_last: bool) -> String {
    let (w, b) = (format!("actor.{idx}.weight"), format!("actor.{idx}.bias"));
    g.init_f32(&w, &[l.outputs as i64, l.inputs as i64], &l.weight);
    g.init_f32(&b, &[l.outputs as i64], &l.bias);
    let out = if is_last { "actions".to_string() } else { format!("actor.{idx}.out") };
    g.node("Gemm", &[x, &w, &b], &out, vec![Attr::Int("transB", 1)])
}

#[derive(Clone, Copy)]
enum Dim {
    Value(i64),
    Param(&'static str),
}

enum Attr {
    Int(&'static str, i64),
    Float(&'static str, f32),
}

#[derive(Default)]
struct Graph {
    nodes: Vec<Vec<u8>>,
    initializers: Vec<Vec<u8>>,
    inputs: Vec<Vec<u8>>,
    outputs: Vec<Vec<u8>>,
}

impl Graph {
    fn node(&mut self, op: &str, inputs: &[&str], output: &str, attrs: Vec<Attr>) -> String {
        let mut n = Vec::new();
        for i in inputs {
            put_str(&mut n, 1, i);
        }
        put_str(&mut n, 2, output);
        put_str(&mut n, 3, &format!("{op}:{output}"));
        put_str(&mut n, 4, op);
        for a in attrs {
            let mut m = Vec::new();
            match a {
                Attr::Int(name, v) => {
                    put_str(&mut m, 1, name);
                    put_varint_field(&mut m, 3, v as u64);
                    put_varint_field(&mut m, 20, 2); // AttributeType INT
                }
                Attr::Float(name, v) => {
                    put_str(&mut m, 1, name);
                    put_key(&mut m, 2, 5);
                    m.extend_from_slice(&v.to_le_bytes());
                    put_varint_field(&mut m, 20, 1); // AttributeType FLOAT
                }
            }
            put_bytes(&mut n, 5, &m);
        }
        self.nodes.push(n);
        output.to_string()
    }

    fn init_f32(&mut self, name: &str, dims: &[i64], data: &[f32]) {
        let raw: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.initializers.push(tensor(name, dims, 1, &raw));
    }

    fn init_i64(&mut self, name: &str, dims: &[i64], data: &[i64]) {
        let raw: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.initializers.push(tensor(name, dims, 7, &raw));
    }

    fn input(&mut self, name: &str, dims: &[Dim]) {
        self.inputs.push(value_info(name, dims));
    }

    fn output(&mut self, name: &str, dims: &[Dim]) {
        self.outputs.push(value_info(name, dims));
    }
}

fn tensor(name: &str, dims: &[i64], data_type: u64, raw: &[u8]) -> Vec<u8> {
    let mut t = Vec::new();
    for &d in dims {
        put_varint_field(&mut t, 1, d as u64);
    }
    put_varint_field(&mut t, 2, data_type);
    put_str(&mut t, 8, name);
    put_bytes(&mut t, 9, raw);
    t
}

fn value_info(name: &str, dims: &[Dim]) -> Vec<u8> {
    let mut shape = Vec::new();
    for d in dims {
        let mut dim = Vec::new();
        match d {
            Dim::Value(v) => put_varint_field(&mut dim, 1, *v as u64),
            Dim::Param(p) => put_str(&mut dim, 2, p),
        }
        put_bytes(&mut shape, 1, &dim);
    }
    let mut tensor_type = Vec::new();
    put_varint_field(&mut tensor_type, 1, 1); // FLOAT
    put_bytes(&mut tensor_type, 2, &shape);
    let mut ty = Vec::new();
    put_bytes(&mut ty, 1, &tensor_type);
    let mut v = Vec::new();
    put_str(&mut v, 1, name);
    put_bytes(&mut v, 2, &ty);
    v
}

fn model(g: &Graph, metadata: &Metadata) -> Vec<u8> {
    let mut graph = Vec::new();
    for n in &g.nodes {
        put_bytes(&mut graph, 1, n);
    }
    put_str(&mut graph, 2, "afrl_actor");
    for t in &g.initializers {
        put_bytes(&mut graph, 5, t);
    }
    for i in &g.inputs {
        put_bytes(&mut graph, 11, i);
    }
    for o in &g.outputs {
        put_bytes(&mut graph, 12, o);
    }
    let mut m = Vec::new();
    put_varint_field(&mut m, 1, IR_VERSION as u64);
    put_str(&mut m, 2, "afrl");
    put_str(&mut m, 3, env!("CARGO_PKG_VERSION"));
    put_bytes(&mut m, 7, &graph);
    let mut opset = Vec::new();
    put_str(&mut opset, 1, "");
    put_varint_field(&mut opset, 2, OPSET as u64);
    put_bytes(&mut m, 8, &opset);
    for (k, v) in metadata {
        let mut e = Vec::new();
        put_str(&mut e, 1, k);
        put_str(&mut e, 2, v);
        put_bytes(&mut m, 14, &e);
    }
    m
}

fn put_varint(buf: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        buf.push((v as u8) | 0x80);
        v >>= 7;
    }
    buf.push(v as u8);
}

fn put_key(buf: &mut Vec<u8>, field: u32, wire: u8) {
    put_varint(buf, ((field as u64) << 3) | wire as u64);
}

fn put_varint_field(buf: &mut Vec<u8>, field: u32, v: u64) {
    put_key(buf, field, 0);
    put_varint(buf, v);
}

fn put_bytes(buf: &mut Vec<u8>, field: u32, bytes: &[u8]) {
    put_key(buf, field, 2);
    put_varint(buf, bytes.len() as u64);
    buf.extend_from_slice(bytes);
}

fn put_str(buf: &mut Vec<u8>, field: u32, s: &str) {
    put_bytes(buf, field, s.as_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varints_encode_as_protobuf() {
        let mut b = Vec::new();
        put_varint(&mut b, 300);
        assert_eq!(b, [0xac, 0x02]);
        let mut b = Vec::new();
        put_varint(&mut b, (-1i64) as u64);
        assert_eq!(b.len(), 10, "negative int64 takes ten bytes");
    }
}
