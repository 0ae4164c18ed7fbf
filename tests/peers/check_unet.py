"""A U-Net member's forward pass recomputed in numpy from its safetensors file (tests/peer_unet.rs).

Reads the weights with a minimal safetensors parser (8-byte header length, JSON header, raw
little-endian data), runs conv3x3 / BatchNorm (eval) / ReLU / 2x2 max-pool / the decoder's
upsampling (nearest-neighbour 2x + conv3x3-BN-ReLU where the file has `up.L.conv`, else the first
format's 2x2 transposed conv) / concat / 1x1 heads / log-variance clamp in float64, and compares every output with ours: absolute
tolerance 1e-4 on values of order 1 (our float32 against float64).
"""

import json
import struct
import sys

import numpy as np


def load_safetensors(path):
    raw = open(path, "rb").read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    out = {}
    for name, info in header.items():
        if name == "__metadata__":
            continue
        start, end = info["data_offsets"]
        dtype = {"F16": "<f2", "F32": "<f4", "F64": "<f8"}[info["dtype"]]
        out[name] = np.frombuffer(raw[8 + n + start : 8 + n + end], dtype=dtype).reshape(info["shape"]).astype(np.float64)
    return out


def conv2d(x, w, b, pad):
    c_out, c_in, k, _ = w.shape
    xp = np.pad(x, ((0, 0), (pad, pad), (pad, pad)))
    h, wd = x.shape[1] + 2 * pad - k + 1, x.shape[2] + 2 * pad - k + 1
    y = np.zeros((c_out, h, wd))
    for a in range(k):
        for bb in range(k):
            y += np.einsum("oc,chw->ohw", w[:, :, a, bb], xp[:, a : a + h, bb : bb + wd])
    return y + b[:, None, None]


def bn(x, p, name):
    m, v = p[f"{name}.running_mean"], p[f"{name}.running_var"]
    return (x - m[:, None, None]) / np.sqrt(v[:, None, None] + 1e-5) * p[f"{name}.weight"][:, None, None] + p[f"{name}.bias"][:, None, None]


def block(x, p, name):
    x = np.maximum(bn(conv2d(x, p[f"{name}.conv1.weight"], p[f"{name}.conv1.bias"], 1), p, f"{name}.bn1"), 0)
    return np.maximum(bn(conv2d(x, p[f"{name}.conv2.weight"], p[f"{name}.conv2.bias"], 1), p, f"{name}.bn2"), 0)


def pool(x):
    c, h, w = x.shape
    return x.reshape(c, h // 2, 2, w // 2, 2).max(axis=(2, 4))


def tconv(x, w, b):
    c_in, c_out, k, _ = w.shape
    _, h, wd = x.shape
    y = np.zeros((c_out, h * k, wd * k))
    for a in range(k):
        for bb in range(k):
            y[:, a::k, bb::k] = np.einsum("co,chw->ohw", w[:, :, a, bb], x)
    return y + b[:, None, None]


def upsample(x, p, level):
    name = f"up.{level}"
    if f"{name}.tconv.weight" in p:
        return tconv(x, p[f"{name}.tconv.weight"], p[f"{name}.tconv.bias"])
    x = x.repeat(2, axis=1).repeat(2, axis=2)
    return np.maximum(bn(conv2d(x, p[f"{name}.conv.weight"], p[f"{name}.conv.bias"], 1), p, f"{name}.bn"), 0)


def main():
    d = json.load(open(sys.argv[1]))
    p = load_safetensors(d["weights"])
    depth = d["depth"]
    x = np.array(d["input"], dtype=np.float64).reshape(d["input_shape"])[0]
    skips = []
    for level in range(depth):
        x = block(x, p, f"down.{level}")
        skips.append(x)
        x = pool(x)
    x = block(x, p, "bottleneck")
    for level in reversed(range(depth)):
        up = upsample(x, p, level)
        x = block(np.concatenate([up, skips[level]], axis=0), p, f"up.{level}.block")
    mean = conv2d(x, p["head_mean.weight"], p["head_mean.bias"], 0)[0]
    log_var = np.clip(conv2d(x, p["head_log_var.weight"], p["head_log_var.bias"], 0)[0], -9, 3)
    dm = np.abs(mean.ravel() - np.array(d["mean"])).max()
    dl = np.abs(log_var.ravel() - np.array(d["log_var"])).max()
    print(f"numpy reference: max |mean diff| {dm:.2e}, max |log-variance diff| {dl:.2e}, output scale {np.abs(mean).max():.2f}")
    sys.exit(0 if dm < 1e-4 and dl < 1e-4 else 1)


if __name__ == "__main__":
    main()
