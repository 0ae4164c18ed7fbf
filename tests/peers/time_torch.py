"""The ensemble in PyTorch (CPU), the authors' framework, for nodes/field_estimator/benches/
ensemble_vs_torch.rs: the same U-Net as nodes/field_estimator/src/ensemble/unet.rs (conv3x3 -
BatchNorm - ReLU blocks, 2x2 max-pool, nearest 2x + conv3x3 - BatchNorm - ReLU up, concat skips,
1x1 mean and log-variance heads, the log-variance clamped to [-9, 3]) with the weights read from our
safetensors files.

Inference: the 5-member forward on the bench's input in every reasonable configuration on a small
machine (members in sequence on 1 or `threads` intra-op threads, one-thread members `threads` at a
time, channels-last memory, BatchNorm folded into the convolutions; torch.compile is left out:
it compiles for minutes per member on 2 cores), each configuration's maps checked against the first's, the best one's against ours.

Training: the same step as ours (batch of 8 inputs 2 x P x P built from the fields and masks
the bench hands over, sensor noise added at the observed cells, heteroscedastic Gaussian NLL over
the cropped n x n output, AdamW lr 1e-3 weight decay 1e-4, BatchNorm on the batch's statistics)
on 1 and `threads` threads, memory in the default layout and channels-last; samples per second
over the steps after the first.

Run by the bench with the bench-only venv (tests/peers/torch_venv.sh). Prints JSON.

usage: time_torch.py MODELS_DIR DATA_JSON"""

import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from check_unet import load_safetensors  # the same minimal safetensors parser

LOG_VAR_MIN, LOG_VAR_MAX = -9.0, 3.0
BN_EPS = 1e-5  # candle_nn's BatchNormConfig default, as ours


class ConvBn(nn.Module):
    def __init__(self, c_in, c_out):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, 3, padding=1)
        self.bn = nn.BatchNorm2d(c_out, eps=BN_EPS)

    def forward(self, x):
        return F.relu(self.bn(self.conv(x)))


class Block(nn.Module):
    def __init__(self, c_in, c_out):
        super().__init__()
        self.conv1 = nn.Conv2d(c_in, c_out, 3, padding=1)
        self.bn1 = nn.BatchNorm2d(c_out, eps=BN_EPS)
        self.conv2 = nn.Conv2d(c_out, c_out, 3, padding=1)
        self.bn2 = nn.BatchNorm2d(c_out, eps=BN_EPS)

    def forward(self, x):
        x = F.relu(self.bn1(self.conv1(x)))
        return F.relu(self.bn2(self.conv2(x)))


class Up(nn.Module):
    def __init__(self, c_in, c_out, c_skip):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, 3, padding=1)
        self.bn = nn.BatchNorm2d(c_out, eps=BN_EPS)
        self.block = Block(c_out + c_skip, c_out)

    def forward(self, x, skip):
        x = F.interpolate(x, scale_factor=2, mode="nearest")
        x = F.relu(self.bn(self.conv(x)))
        return self.block(torch.cat([x, skip], dim=1))


class UNet(nn.Module):
    """Channels read from the weights: `down.L.conv1.weight` is (c_out, c_in, 3, 3)."""

    def __init__(self, weights, depth):
        super().__init__()
        ch = lambda name: weights[name].shape[0]
        cin = lambda name: weights[name].shape[1]
        self.down = nn.ModuleList(Block(cin(f"down.{l}.conv1.weight"), ch(f"down.{l}.conv1.weight")) for l in range(depth))
        self.bottleneck = Block(cin("bottleneck.conv1.weight"), ch("bottleneck.conv1.weight"))
        self.up = nn.ModuleList(
            Up(cin(f"up.{l}.conv.weight"), ch(f"up.{l}.conv.weight"), ch(f"down.{l}.conv2.weight")) for l in range(depth)
        )
        self.head_mean = nn.Conv2d(cin("head_mean.weight"), 1, 1)
        self.head_log_var = nn.Conv2d(cin("head_log_var.weight"), 1, 1)
        self.depth = depth

    def forward(self, x):
        skips = []
        for block in self.down:
            x = block(x)
            skips.append(x)
            x = F.max_pool2d(x, 2)
        x = self.bottleneck(x)
        for level in reversed(range(self.depth)):
            x = self.up[level](x, skips[level])
        return self.head_mean(x), self.head_log_var(x).clamp(LOG_VAR_MIN, LOG_VAR_MAX)


def member(path, depth):
    weights = {k: torch.from_numpy(v.astype(np.float32)) for k, v in load_safetensors(path).items()}
    if "up.0.conv.weight" not in weights:
        raise SystemExit(f"{path}: only the nearest_conv upsampling is built here")
    net = UNet(weights, depth)
    missing, unexpected = net.load_state_dict(weights, strict=False)
    if unexpected or [m for m in missing if not m.endswith("num_batches_tracked")]:
        raise SystemExit(f"{path}: weights do not fit the U-Net: missing {missing}, unexpected {unexpected}")
    return net.eval()


def median_time(run, repeats):
    run()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def inference(nets, data, manifest, threads):
    padded, size, repeats = manifest["unet"]["padded_size"], data["size"], data["repeats"]
    x = torch.from_numpy(np.array(data["input"], np.float32).reshape(1, 2, padded, padded))
    off = (padded - size) // 2
    scale = float(manifest.get("variance_scale", 1.0))
    x_last = x.contiguous(memory_format=torch.channels_last)
    last = [n.to(memory_format=torch.channels_last) for n in [member_copy(n) for n in nets]]
    folded = [fold_batch_norm(member_copy(n)) for n in nets]
    folded_last = [m.to(memory_format=torch.channels_last) for m in [member_copy(n) for n in folded]]
    pool = ThreadPoolExecutor(threads)

    def seq(ms, inp):
        return lambda: [m(inp) for m in ms]

    configs = [
        ("5 members in sequence, 1 thread", 1, seq(nets, x)),
        (f"5 members in sequence, {threads} threads", threads, seq(nets, x)),
        (f"5 one-thread members, {threads} at a time", 1, lambda: list(pool.map(lambda m: m(x), nets))),
        (f"channels-last, 5 members in sequence, {threads} threads", threads, seq(last, x_last)),
        (f"BatchNorm folded into the convolutions, 5 in sequence, {threads} threads", threads, seq(folded, x)),
        ("BatchNorm folded into the convolutions, 5 in sequence, 1 thread", 1, seq(folded, x)),
        (f"BatchNorm folded, 5 one-thread members, {threads} at a time", 1, lambda: list(pool.map(lambda m: m(x), folded))),
        (f"BatchNorm folded, channels-last, 5 one-thread members, {threads} at a time", 1,
         lambda: list(pool.map(lambda m: m(x_last), folded_last))),
    ]

    def maps_of(outs):
        crop = lambda t: t[0, 0, off : off + size, off : off + size].reshape(-1).float().numpy().astype(np.float64)
        means = np.stack([crop(o[0]) for o in outs])
        log_vars = np.stack([crop(o[1]) for o in outs])
        return {"mean": means.mean(0), "epistemic": scale * means.var(0), "aleatoric": scale * np.exp(log_vars).mean(0)}

    results, maps = [], []
    with torch.inference_mode():
        for name, t, run in configs:
            torch.set_num_threads(t)
            maps.append(maps_of(run()))
        times = {name: [] for name, _, _ in configs}
        for _ in range(repeats):  # round-robin: a slow spell of the machine hits each alike
            for name, t, run in configs:
                torch.set_num_threads(t)
                t0 = time.perf_counter()
                run()
                times[name].append(time.perf_counter() - t0)
    for name, t, _ in configs:
        results.append({"config": name, "median_s": float(np.median(times[name]))})
    agree = max(float(np.max(np.abs(m[k] - maps[0][k]))) for m in maps for k in m)
    best = min(range(len(results)), key=lambda i: results[i]["median_s"])
    diffs = {k: float(np.max(np.abs(maps[best][k] - np.array(data[k])))) for k in maps[best]}
    return {"configs": results, "best": results[best], "configs_agree_to": agree, "max_abs_diff": diffs}


@torch.no_grad()
def fold_batch_norm(net):
    """Eval-mode BatchNorm folded into the convolution before it (what TorchScript's freeze did;
    torch 2.16 has no TorchScript freeze)."""
    def fold(conv, bn):
        k = bn.weight / torch.sqrt(bn.running_var + bn.eps)
        conv.weight.mul_(k[:, None, None, None])
        conv.bias.copy_((conv.bias - bn.running_mean) * k + bn.bias)

    for m in net.modules():
        pairs = [("conv1", "bn1"), ("conv2", "bn2"), ("conv", "bn")]
        for c, b in pairs:
            if hasattr(m, c) and hasattr(m, b):
                fold(getattr(m, c), getattr(m, b))
                setattr(m, b, nn.Identity())
    return net


def member_copy(net):
    import copy

    return copy.deepcopy(net)


def training(net, data, manifest, threads):
    t = data["train"]
    n, padded, batch, steps = t["size"], manifest["unet"]["padded_size"], t["batch_size"], t["steps"]
    fields = np.fromfile(t["fields"], dtype="<f4").reshape(-1, n, n)
    masks = np.fromfile(t["masks"], dtype=np.uint8).reshape(-1, n, n)
    off = (padded - n) // 2
    rng = np.random.default_rng(0)

    def make_batch(step):
        idx = [(step * batch + k) % len(fields) for k in range(batch)]
        x = np.zeros((batch, 2, padded, padded), np.float32)
        for k, i in enumerate(idx):
            m = masks[i] == 1
            noisy = np.clip(fields[i] + t["noise_std"] * rng.standard_normal((n, n)), 0, 1)
            x[k, 0, off : off + n, off : off + n] = m
            x[k, 1, off : off + n, off : off + n] = np.where(m, noisy, 0)
        return torch.from_numpy(x), torch.from_numpy(fields[idx][:, None].copy())

    results = []
    for config_threads, last in [(t, l) for l in (False, True) for t in sorted({1, threads})]:
        torch.set_num_threads(config_threads)
        model = member_copy(net).train()
        if last:
            model = model.to(memory_format=torch.channels_last)
        opt = torch.optim.AdamW(model.parameters(), lr=1e-3, weight_decay=1e-4)
        stamps = []
        for step in range(steps):
            x, y = make_batch(step)
            if last:
                x = x.contiguous(memory_format=torch.channels_last)
            mu, lv = model(x)
            mu, lv = mu[:, :, off : off + n, off : off + n], lv[:, :, off : off + n, off : off + n]
            loss = 0.5 * (lv + (mu - y) ** 2 * torch.exp(-lv)).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            stamps.append(time.perf_counter())
        secs = stamps[-1] - stamps[0]
        sps = (steps - 1) * batch / secs
        name = f"{config_threads} thread{'s' if config_threads > 1 else ''}" + (", channels-last" if last else "")
        results.append({"config": name, "threads": config_threads,
                        "samples_per_s": sps, "per_core": sps / config_threads, "last_loss": float(loss)})
    best = max(results, key=lambda r: r["per_core"])
    return {"configs": results, "best_per_core": best}


def main():
    models, data = Path(sys.argv[1]), json.loads(Path(sys.argv[2]).read_text())
    manifest = json.loads((models / "ensemble.json").read_text())
    depth, threads = manifest["unet"]["depth"], data["threads"]
    torch.manual_seed(0)
    nets = [member(models / f, depth) for f in manifest["members"]]
    params = sum(p.numel() for p in nets[0].parameters())
    out = {"torch": torch.__version__, "parameters_per_member": params, "threads": threads,
           "inference": inference(nets, data, manifest, threads)}
    if "train" in data:
        out["training"] = training(nets[0], data, manifest, threads)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
