#!/usr/bin/env python3
"""PHRIT as a PyTorch layer (an example; torch is not a dependency of phrit).

`PhritLayer(keypoints, gamma)` returns the posed vertices; autograd reaches the keypoints and
the shape code through `Model.pose_vjp`, so PHRIT can sit inside a model like a MANO layer.

    python examples/torch_layer.py      # fits keypoints and γ to a target mesh by Adam
"""

import numpy as np
import torch

import phrit


class _Pose(torch.autograd.Function):
    @staticmethod
    def forward(ctx, keypoints, gamma, model, hand, resolution):
        kp = keypoints.detach().cpu().numpy()
        g = gamma.detach().cpu().numpy()
        v = model.pose(kp, hand=hand, gamma=g, resolution=resolution).vertices
        ctx.save_for_backward(keypoints, gamma)
        ctx.phrit = (model, hand, resolution)
        return torch.from_numpy(v).to(keypoints.device)

    @staticmethod
    def backward(ctx, grad_vertices):
        keypoints, gamma = ctx.saved_tensors
        model, hand, resolution = ctx.phrit
        dk, dg = model.pose_vjp(
            keypoints.detach().cpu().numpy(),
            gamma.detach().cpu().numpy(),
            grad_vertices.detach().cpu().numpy(),
            hand=hand,
            resolution=resolution,
        )
        dev = keypoints.device
        return (
            torch.from_numpy(dk).to(dev, keypoints.dtype),
            torch.from_numpy(dg).to(dev, gamma.dtype),
            None,
            None,
            None,
        )


class PhritLayer(torch.nn.Module):
    """keypoints (21, 3) or (B, 21, 3), gamma (D,) or (B, D) → vertices (V, 3) or (B, V, 3)."""

    def __init__(self, model=None, hand="right", resolution=64):
        super().__init__()
        self.model = model or phrit.Model()
        self.hand = hand
        self.resolution = resolution

    def forward(self, keypoints, gamma):
        return _Pose.apply(keypoints, gamma, self.model, self.hand, self.resolution)


def main():
    layer = PhritLayer()
    m = layer.model
    target = torch.from_numpy(m.pose(phrit.preset("ok"), gamma=m.identity(2), resolution=64).vertices)
    kp = torch.tensor(phrit.preset("rest"), requires_grad=True)
    gamma = torch.tensor(m.mean_gamma(), requires_grad=True)
    opt = torch.optim.Adam([{"params": [kp], "lr": 1e-3}, {"params": [gamma], "lr": 1e-2}])
    for step in range(101):
        opt.zero_grad()
        loss = ((layer(kp, gamma) - target) ** 2).sum(dim=1).mean()
        loss.backward()
        opt.step()
        if step % 20 == 0:
            print(f"step {step:3d}: mean squared vertex error {loss.item() * 1e6:.2f} mm²")


if __name__ == "__main__":
    main()
