"""The ensemble on ONNX Runtime, for benches/ensemble_vs_onnx.rs: builds each member's U-Net as an
ONNX graph (Conv, BatchNormalization, Relu, MaxPool, Resize (nearest) or ConvTranspose, Concat, Clip: the same
architecture as nodes/field_estimator/src/ensemble/unet.rs) with the weights read from our
safetensors files and times the 5-member forward on the bench's input in every reasonable
configuration of ONNX Runtime on a small machine, so that ours is compared with its best:
one session per member run one after another (intra-op pool of 1 or `threads` threads, the
pool spinning or not), one-thread sessions run `threads` at a time from a thread pool, and one
graph holding all five members (sequential or parallel executor). Prints as JSON every
configuration's median seconds of `repeats` runs, the best one, and the largest difference between
the best configuration's ensemble maps and ours (every configuration's maps must agree).

usage: time_onnx.py MODELS_DIR DATA_JSON"""

import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from onnx import TensorProto, helper, numpy_helper

from check_unet import load_safetensors  # the same minimal safetensors parser

LOG_VAR_MIN, LOG_VAR_MAX = -9.0, 3.0
BN_EPS = 1e-5  # candle_nn's BatchNormConfig default


def read_safetensors(path):
    return {k: v.astype(np.float32) for k, v in load_safetensors(path).items()}


def member_graph(weights, depth, padded):
    nodes, inits = [], []

    def init(name):
        inits.append(numpy_helper.from_array(weights[name], name))
        return name

    def conv(prefix, x, pad):
        y = f"{prefix}.out"
        nodes.append(helper.make_node("Conv", [x, init(f"{prefix}.weight"), init(f"{prefix}.bias")], [y], pads=[pad] * 4))
        return y

    def bn_relu(prefix, x):
        y = f"{prefix}.out"
        ins = [x] + [init(f"{prefix}.{k}") for k in ("weight", "bias", "running_mean", "running_var")]
        nodes.append(helper.make_node("BatchNormalization", ins, [y], epsilon=BN_EPS))
        nodes.append(helper.make_node("Relu", [y], [y + ".relu"]))
        return y + ".relu"

    def block(prefix, x):
        x = bn_relu(f"{prefix}.bn1", conv(f"{prefix}.conv1", x, 1))
        return bn_relu(f"{prefix}.bn2", conv(f"{prefix}.conv2", x, 1))

    h, skips = "x", []
    for level in range(depth):
        h = block(f"down.{level}", h)
        skips.append(h)
        nodes.append(helper.make_node("MaxPool", [h], [h + ".pool"], kernel_shape=[2, 2], strides=[2, 2]))
        h = h + ".pool"
    h = block("bottleneck", h)
    for level in reversed(range(depth)):
        t = f"up.{level}"
        if f"{t}.tconv.weight" in weights:
            c = f"{t}.tconv"
            nodes.append(helper.make_node("ConvTranspose", [h, init(f"{c}.weight"), init(f"{c}.bias")], [t + ".out"], kernel_shape=[2, 2], strides=[2, 2]))
            up = t + ".out"
        else:  # nearest-neighbour 2x, then conv3x3 - BatchNorm - ReLU
            scales = numpy_helper.from_array(np.array([1, 1, 2, 2], np.float32), t + ".scales")
            inits.append(scales)
            nodes.append(helper.make_node("Resize", [h, "", t + ".scales"], [t + ".resized"], mode="nearest", coordinate_transformation_mode="asymmetric", nearest_mode="floor"))
            up = bn_relu(f"{t}.bn", conv(f"{t}.conv", t + ".resized", 1))
        nodes.append(helper.make_node("Concat", [up, skips[level]], [t + ".cat"], axis=1))
        h = block(f"up.{level}.block", t + ".cat")
    mean = conv("head_mean", h, 0)
    lv = conv("head_log_var", h, 0)
    lo = numpy_helper.from_array(np.array(LOG_VAR_MIN, np.float32), "lv_min")
    hi = numpy_helper.from_array(np.array(LOG_VAR_MAX, np.float32), "lv_max")
    inits += [lo, hi]
    nodes.append(helper.make_node("Clip", [lv, "lv_min", "lv_max"], ["log_var"]))
    nodes.append(helper.make_node("Identity", [mean], ["mean"]))
    graph = helper.make_graph(
        nodes,
        "unet_member",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 2, padded, padded])],
        [helper.make_tensor_value_info(n, TensorProto.FLOAT, [1, 1, padded, padded]) for n in ("mean", "log_var")],
        inits,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8)
    onnx.checker.check_model(model)
    return model


def merged_graph(members):
    """One graph holding every member: the input shared, each member's names prefixed."""
    nodes, inits, outputs = [], [], []
    for k, model in enumerate(members):
        g = model.graph
        rename = lambda n, k=k: n if n in ("x", "") else f"m{k}.{n}"
        for init in g.initializer:
            t = onnx.TensorProto()
            t.CopyFrom(init)
            t.name = rename(init.name)
            inits.append(t)
        for node in g.node:
            n = onnx.NodeProto()
            n.CopyFrom(node)
            n.input[:] = [rename(i) for i in node.input]
            n.output[:] = [rename(o) for o in node.output]
            n.name = rename(node.name or f"{node.op_type}_{len(nodes)}")
            nodes.append(n)
        for out in g.output:
            o = onnx.ValueInfoProto()
            o.CopyFrom(out)
            o.name = rename(out.name)
            outputs.append(o)
    graph = helper.make_graph(nodes, "unet_ensemble", list(members[0].graph.input), outputs, inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=8)
    onnx.checker.check_model(model)
    return model


def options(intra, spinning, parallel=False, inter=1):
    o = ort.SessionOptions()
    o.intra_op_num_threads = intra
    o.inter_op_num_threads = inter
    o.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    o.execution_mode = ort.ExecutionMode.ORT_PARALLEL if parallel else ort.ExecutionMode.ORT_SEQUENTIAL
    o.add_session_config_entry("session.intra_op.allow_spinning", "1" if spinning else "0")
    o.add_session_config_entry("session.inter_op.allow_spinning", "1" if spinning else "0")
    return o


def session(model, opts):
    return ort.InferenceSession(model.SerializeToString(), opts, providers=["CPUExecutionProvider"])


def main():
    models, data = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text())
    manifest = json.loads((models / "ensemble.json").read_text())
    depth, padded = manifest["unet"]["depth"], manifest["unet"]["padded_size"]
    threads, repeats = data["threads"], data["repeats"]
    graphs = [member_graph(read_safetensors(models / f), depth, padded) for f in manifest["members"]]
    merged = merged_graph(graphs)
    x = np.array(data["input"], np.float32).reshape(1, 2, padded, padded)
    feed = {"x": x}

    def in_sequence(sessions):
        return lambda: [s.run(None, feed) for s in sessions]

    def at_a_time(sessions, pool):
        return lambda: list(pool.map(lambda s: s.run(None, feed), sessions))

    def one_graph(s):
        def run():
            out = s.run(None, feed)
            return [out[2 * k : 2 * k + 2] for k in range(len(out) // 2)]

        return run

    pool = ThreadPoolExecutor(threads)
    configs = []
    for spinning in (True, False):
        spin = "spinning" if spinning else "not spinning"
        configs.append((f"5 sessions in sequence, intra-op {threads} threads, {spin}",
                        in_sequence([session(g, options(threads, spinning)) for g in graphs])))
        configs.append((f"one graph of 5 members, intra-op {threads} threads, {spin}",
                        one_graph(session(merged, options(threads, spinning)))))
        configs.append((f"one graph of 5 members, parallel executor, inter-op {threads} x intra-op 1, {spin}",
                        one_graph(session(merged, options(1, spinning, parallel=True, inter=threads)))))
    configs.append(("5 sessions in sequence, intra-op 1 thread",
                    in_sequence([session(g, options(1, False)) for g in graphs])))
    configs.append((f"5 one-thread sessions, {threads} at a time",
                    at_a_time([session(g, options(1, False)) for g in graphs], pool)))
    configs.append(("one graph of 5 members, intra-op 1 thread",
                    one_graph(session(merged, options(1, False)))))

    size = data["size"]
    off = (padded - size) // 2
    crop = lambda a: a[0, 0, off : off + size, off : off + size].reshape(-1)
    scale = float(manifest.get("variance_scale", 1.0))  # the manifest's post-hoc factor

    def maps_of(outs):
        means = np.stack([crop(o[0]) for o in outs])
        log_vars = np.stack([crop(o[1]) for o in outs])
        return {"mean": means.mean(0), "epistemic": scale * means.var(0),
                "aleatoric": scale * np.exp(log_vars).mean(0)}

    results, maps = [], []
    # Round-robin over the configurations, so that a slow spell of the machine hits each alike.
    times = {name: [] for name, _ in configs}
    for name, run in configs:  # warm-up, and every configuration's maps
        maps.append(maps_of(run()))
    for _ in range(repeats):
        for name, run in configs:
            t0 = time.perf_counter()
            run()
            times[name].append(time.perf_counter() - t0)
    for name, _ in configs:
        results.append({"config": name, "median_s": float(np.median(times[name]))})
    agree = max(float(np.max(np.abs(m[k] - maps[0][k]))) for m in maps for k in m)
    best = min(range(len(results)), key=lambda i: results[i]["median_s"])
    diffs = {k: float(np.max(np.abs(maps[best][k] - np.array(data[k])))) for k in maps[best]}
    print(json.dumps({
        "onnxruntime": ort.__version__,
        "configs": results,
        "best": results[best],
        "configs_agree_to": agree,
        "max_abs_diff": diffs,
        "threads": threads,
    }))


if __name__ == "__main__":
    main()
