"""Rewrites one of MediaPipe's .tflite hand models into the form phrit's runtime reads.

    python to_float32.py IN.tflite OUT.tflite

Three rewrites, each checked below against TensorFlow Lite's own interpreter on the original:

1. DEQUANTIZE: the float16 weights are widened to float32 (exact) and stored in the tensors
   the DEQUANTIZE ops wrote, and the ops are dropped (tract-tflite 0.23.9 has no DEQUANTIZE).
2. PRELU (the palm detector): max(x, 0) + alpha * min(x, 0), the same number bit for bit
   (tract-tflite has no PRELU).
3. MEAN over H and W (the landmark model's global pooling): an AVERAGE_POOL_2D over the whole
   image and a RESHAPE (tract-tflite 0.23.9 computes a float MEAN as a sum times a quantised
   scale, which rounds it to an integer).

Run by convert.sh; needs tensorflow-cpu 2.15.
"""
import sys

import numpy as np
import tensorflow as tf
from tensorflow.lite.python import schema_py_generated as S
from tensorflow.lite.tools import flatbuffer_utils as fu

B = S.BuiltinOperator


def opcode(model, op):
    c = model.operatorCodes[op.opcodeIndex]
    return max(c.builtinCode, c.deprecatedBuiltinCode)


def code_index(model, builtin):
    for i, c in enumerate(model.operatorCodes):
        if max(c.builtinCode, c.deprecatedBuiltinCode) == builtin:
            return i
    c = S.OperatorCodeT()
    c.builtinCode, c.deprecatedBuiltinCode, c.version = builtin, min(builtin, 127), 1
    model.operatorCodes.append(c)
    return len(model.operatorCodes) - 1


def add_buffer(model, array):
    b = S.BufferT()
    b.data = np.frombuffer(array.tobytes(), np.uint8)
    model.buffers.append(b)
    return len(model.buffers) - 1


def add_tensor(graph, name, shape, dtype=S.TensorType.FLOAT32, buffer=0):
    t = S.TensorT()
    t.shape, t.type, t.buffer, t.name = np.array(shape, np.int32), dtype, buffer, name
    graph.tensors.append(t)
    return len(graph.tensors) - 1


def add_op(model, builtin, inputs, outputs, options_type, options):
    o = S.OperatorT()
    o.opcodeIndex = code_index(model, builtin)
    o.inputs, o.outputs = np.array(inputs, np.int32), np.array(outputs, np.int32)
    o.builtinOptionsType, o.builtinOptions = options_type, options
    return o


def dequantize(model, graph):
    kept = []
    for op in graph.operators:
        if opcode(model, op) != B.DEQUANTIZE:
            kept.append(op)
            continue
        src, dst = graph.tensors[op.inputs[0]], graph.tensors[op.outputs[0]]
        assert src.type == S.TensorType.FLOAT16, src.name
        half = np.frombuffer(bytes(model.buffers[src.buffer].data), np.float16)
        dst.buffer = add_buffer(model, half.astype(np.float32))
        model.buffers[src.buffer].data = None  # the float16 copy is no longer read
    graph.operators = kept


def prelu(model, graph):
    kept, zero = [], None
    for op in graph.operators:
        if opcode(model, op) != B.PRELU:
            kept.append(op)
            continue
        if zero is None:
            zero = add_tensor(graph, b"prelu_zero", [], buffer=add_buffer(model, np.zeros((), np.float32)))
        (x, alpha), y = op.inputs, op.outputs[0]
        shape, name = graph.tensors[x].shape, graph.tensors[y].name
        pos, neg, scaled = (add_tensor(graph, name + s, shape) for s in (b"_pos", b"_neg", b"_scaled"))
        mm = S.BuiltinOptions.MaximumMinimumOptions
        mul, add = S.MulOptionsT(), S.AddOptionsT()
        mul.fusedActivationFunction = add.fusedActivationFunction = 0
        kept += [
            add_op(model, B.MAXIMUM, [x, zero], [pos], mm, S.MaximumMinimumOptionsT()),
            add_op(model, B.MINIMUM, [x, zero], [neg], mm, S.MaximumMinimumOptionsT()),
            add_op(model, B.MUL, [neg, alpha], [scaled], S.BuiltinOptions.MulOptions, mul),
            add_op(model, B.ADD, [pos, scaled], [y], S.BuiltinOptions.AddOptions, add),
        ]
    graph.operators = kept


def global_mean(model, graph):
    kept = []
    for op in graph.operators:
        if opcode(model, op) != B.MEAN:
            kept.append(op)
            continue
        x, y = op.inputs[0], op.outputs[0]
        axes = np.frombuffer(bytes(model.buffers[graph.tensors[op.inputs[1]].buffer].data), np.int32)
        _, h, w, c = graph.tensors[x].shape
        assert sorted(axes) == [1, 2], axes
        name = graph.tensors[y].name
        pooled = add_tensor(graph, name + b"_pool", [1, 1, 1, c])
        shape = add_tensor(graph, name + b"_shape", [2], S.TensorType.INT32,
                           add_buffer(model, np.array([1, c], np.int32)))
        pool = S.Pool2DOptionsT()
        pool.padding, pool.strideW, pool.strideH = S.Padding.VALID, 1, 1
        pool.filterWidth, pool.filterHeight, pool.fusedActivationFunction = int(w), int(h), 0
        reshape = S.ReshapeOptionsT()
        reshape.newShape = [1, int(c)]
        kept += [
            add_op(model, B.AVERAGE_POOL_2D, [x], [pooled], S.BuiltinOptions.Pool2DOptions, pool),
            add_op(model, B.RESHAPE, [pooled, shape], [y], S.BuiltinOptions.ReshapeOptions, reshape),
        ]
    graph.operators = kept


def outputs(path, x):
    it = tf.lite.Interpreter(model_path=path)
    it.allocate_tensors()
    it.set_tensor(it.get_input_details()[0]["index"], x)
    it.invoke()
    return [it.get_tensor(o["index"]) for o in it.get_output_details()]


def main(src, dst):
    model = fu.read_model(src)
    for graph in model.subgraphs:
        dequantize(model, graph)
        prelu(model, graph)
        global_mean(model, graph)
    fu.write_model(model, dst)
    side = int(fu.read_model(dst).subgraphs[0].tensors[model.subgraphs[0].inputs[0]].shape[1])
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(4):
        x = rng.random((1, side, side, 3), np.float32)
        pairs = zip(outputs(src, x), outputs(dst, x))
        worst = max([worst] + [float(np.abs(a - b).max()) for a, b in pairs])
        assert worst < 1e-3, f"{dst}: differs from {src} by {worst}"
    print(f"{dst}: the same outputs as {src} within {worst:.2g} (TensorFlow Lite, random inputs)")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
