"""The ensemble on ONNX Runtime, for benches/ensemble_vs_onnx.rs: builds each member's U-Net as an
ONNX graph (Conv, BatchNormalization, Relu, MaxPool, Resize (nearest) or ConvTranspose, Concat, Clip: the same
architecture as nodes/field_estimator/src/ensemble/unet.rs) with the weights read from our
safetensors files, runs the 5-member forward on the bench's input, and prints as JSON the median
seconds of `repeats` runs and the largest difference between its ensemble maps and ours.

usage: time_onnx.py MODELS_DIR DATA_JSON"""

import json
import sys
import time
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


def main():
    models, data = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text())
    manifest = json.loads((models / "ensemble.json").read_text())
    depth, padded = manifest["unet"]["depth"], manifest["unet"]["padded_size"]
    options = ort.SessionOptions()
    options.intra_op_num_threads = data["threads"]
    options.inter_op_num_threads = 1
    options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    sessions = [
        ort.InferenceSession(member_graph(read_safetensors(models / f), depth, padded).SerializeToString(), options, providers=["CPUExecutionProvider"])
        for f in manifest["members"]
    ]
    x = np.array(data["input"], np.float32).reshape(1, 2, padded, padded)
    for s in sessions:  # warm-up
        s.run(None, {"x": x})
    times = []
    for _ in range(data["repeats"]):
        t0 = time.perf_counter()
        outs = [s.run(None, {"x": x}) for s in sessions]
        times.append(time.perf_counter() - t0)
    size = data["size"]
    off = (padded - size) // 2
    crop = lambda a: a[0, 0, off : off + size, off : off + size].reshape(-1)
    means = np.stack([crop(o[0]) for o in outs])
    log_vars = np.stack([crop(o[1]) for o in outs])
    # The manifest's post-hoc factor on both variance maps (absent: 1).
    scale = float(manifest.get("variance_scale", 1.0))
    maps = {"mean": means.mean(0), "epistemic": scale * means.var(0),
            "aleatoric": scale * np.exp(log_vars).mean(0)}
    diffs = {k: float(np.max(np.abs(maps[k] - np.array(data[k])))) for k in maps}
    print(json.dumps({"median_s": float(np.median(times)), "max_abs_diff": diffs, "threads": data["threads"]}))


if __name__ == "__main__":
    main()
