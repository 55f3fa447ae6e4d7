"""Many seeds at once: S independent DQN agents trained in lockstep in one process.

A 4-64-64-2 network is far too small to keep a CPU busy: one learning step on a batch of 64
costs ≈ 0.5 ms, mostly fixed overhead. Stacking the weights of S agents into ``(S, in, out)``
tensors turns S small matrix products into one batched product (``torch.baddbmm``), so the
overhead is paid once per step for all S agents instead of S times.

Nothing else is shared: each seed is a :class:`~dqn_lessons.train.SeedRun`, the object
:func:`dqn_lessons.train.train` runs, with its own environment, replay memory, ε schedule and
random generator, and its own slice of the stacked weights; only the greedy actions and the
gradient steps come from the stacked networks. Adam is elementwise, so one Adam over the stacked tensors is S
independent Adams; the loss is the *sum* of the per-seed mean losses, so each slice's
gradient is its own seed's gradient. ``tests/test_batched.py`` checks one batched learning
step against S single-agent steps on the same data.

Each seed starts learning when *its own* memory holds ``learning_starts`` transitions, as it
would alone. A ring buffer holds one transition per step until it is full, so with uniform,
quantile or prioritized memories every seed starts at the same step, and torch's fused Adam —
whose step counter (and so its bias correction) is one number per tensor — is exact for all
of them. A cluster memory's length falls behind the step count once a cluster is full, by a
different amount for each seed; for it the learner uses :class:`SliceAdam`, the same Adam with
one step counter per seed, and a seed that is not learning yet gets no update at all. Either
way a seed's numbers do not depend on which other seeds share its run (tested bitwise for
every memory kind, and for clipped steps on lesson 10's larger network: each seed's gradient
norm is reduced on its own, see :meth:`_BatchedLearner.clip_gradients`).

The lessons use the simple :func:`~dqn_lessons.train.train`; this module is for the many-seed
comparisons of lessons 08–10.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import time
from collections.abc import Sequence
from dataclasses import replace
from functools import partial

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from .agent import (
    DQNAgent,
    apply_gradient_step,
    bootstrap_targets,
    target_network_values,
    td_loss,
    torch_threads,
)
from .config import DQNConfig
from .memory import Batch
from .seeding import check_seeds
from .train import SeedRun, TrainResult
from .validation import check_int

__all__ = ["BatchedQNetwork", "FusedSliceAdam", "SliceAdam", "train_many"]


BIAS_PAD = 16
"""Biases are stored padded to a multiple of this many values per seed (see BatchedQNetwork)."""

TRIM_EVERY = 500
"""Steps of a group between two calls of :func:`release_free_memory` in ``train_many``."""


def _load_malloc_trim():
    """glibc's ``malloc_trim``, or None where the C library has none (macOS, Windows, musl)."""
    name = ctypes.util.find_library("c")
    if name is None:
        return None
    try:
        trim = ctypes.CDLL(name).malloc_trim
    except (OSError, AttributeError):
        return None
    trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    return trim


_MALLOC_TRIM = _load_malloc_trim()


def release_free_memory() -> bool:
    """Give the C heap's free pages back to the system (glibc's ``malloc_trim(0)``).

    Why ``train_many`` needs it: on LunarLander with 10 seeds the C heap grew by about 0.3 MB
    per step (18 GB after 170 000 steps of one grid worker, when the machine ran out of
    memory); on Acrobot it does not. Fragmentation is the likeliest cause: Box2D's small
    allocations land in the space the megabyte-sized tensors of a batched gradient step free,
    the next step's tensors no longer fit there, and glibc grows the heap instead. The growth
    goes away when every large tensor gets its own mapping (``mallopt(M_MMAP_THRESHOLD, ...)``
    at 128 KiB or 1 MiB, but 1.4–1.7 × slower) and when the free pages inside the heap are
    given back, which is what trimming every :data:`TRIM_EVERY` steps does, at about the
    same speed (``benchmarks/bench_heap_growth.py``). Returns whether anything was released;
    a no-op returning False where the C library has no ``malloc_trim``.

    >>> isinstance(release_free_memory(), bool)
    True
    """
    return bool(_MALLOC_TRIM(0)) if _MALLOC_TRIM is not None else False


class BatchedQNetwork(nn.Module):
    """S MLPs with stacked weights: ``(S, N, state_dim) → (S, N, n_actions)``.

    Built from S :class:`~dqn_lessons.networks.QNetwork` s (their weights are copied), so each
    slice starts exactly where the corresponding single agent would.

    Each bias is stored padded with zeros to a multiple of :data:`BIAS_PAD` values per seed;
    the forward uses only its real part, so the padding gets zero gradients and stays zero. Why:
    vectorised CPU kernels (torch's fused Adam among them) compute whole vectors of 8 or 16
    floats and the leftover elements one by one, which rounds differently. The output bias of a
    2-action network has 2 values per seed, so with S seeds stacked, which seeds fall into the
    leftover part would depend on S — and a seed's numbers on how many seeds share its run.
    Padded, every tensor holds a whole number of vectors per seed (the weights already do for
    hidden sizes that are multiples of 16), and a seed's numbers are the same in any group.
    """

    def __init__(self, networks: Sequence[nn.Module]):
        super().__init__()
        per_net = [[m for m in net.modules() if isinstance(m, nn.Linear)] for net in networks]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        self.widths: list[int] = []
        for layer in zip(*per_net, strict=True):
            width = layer[0].out_features
            padded = -(-width // BIAS_PAD) * BIAS_PAD
            bias = torch.zeros(len(layer), 1, padded)
            bias[:, 0, :width] = torch.stack([lin.bias.detach() for lin in layer])
            self.weights.append(nn.Parameter(torch.stack([lin.weight.detach().T for lin in layer])))
            self.biases.append(nn.Parameter(bias))
            self.widths.append(width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        last = len(self.weights) - 1
        for i, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.baddbmm(bias[..., : self.widths[i]], x, weight)
            if i < last:
                x = torch.relu(x)
        return x

    @torch.no_grad()
    def replace(self, index: int, network: nn.Module) -> None:
        """Write a single ``QNetwork``'s weights into slice ``index`` (a new seed takes the
        slot of one that finished); the bias padding stays zero."""
        linears = [m for m in network.modules() if isinstance(m, nn.Linear)]
        for lin, weight, bias, width in zip(
            linears, self.weights, self.biases, self.widths, strict=True
        ):
            weight[index] = lin.weight.detach().T
            bias[index] = 0.0
            bias[index, 0, :width] = lin.bias.detach()

    def copy_into(self, index: int, network: nn.Module) -> None:
        """Write slice ``index`` into a single ``QNetwork`` of the same shape."""
        linears = [m for m in network.modules() if isinstance(m, nn.Linear)]
        with torch.no_grad():
            for lin, weight, bias, width in zip(
                linears, self.weights, self.biases, self.widths, strict=True
            ):
                lin.weight.copy_(weight[index].T)
                lin.bias.copy_(bias[index, 0, :width])


class SliceAdam:
    """Adam over stacked ``(S, …)`` parameters, with one step counter per slice (seed).

    torch's Adam keeps one step count per tensor, so all S slices of a stacked tensor share
    their bias correction ``1 − β^t``. When seeds start learning at different steps, each needs
    its own ``t``: this optimiser keeps an ``(S,)`` count and updates only the slices named by a
    boolean mask; the others keep their weights and moments unchanged. The arithmetic is
    Adam's (Kingma & Ba, 2015), elementwise, so a slice's result does not depend on the others.

    Args:
        params: the stacked parameters (each with the seed axis first).
        lr, betas, eps: as ``torch.optim.Adam``.
    """

    def __init__(self, params, lr: float, betas=(0.9, 0.999), eps: float = 1e-8):
        self.params = list(params)
        self.lr, (self.beta1, self.beta2), self.eps = float(lr), betas, float(eps)
        n = self.params[0].shape[0]
        self.steps = torch.zeros(n, dtype=torch.float64)
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]
        self._scratch = [(torch.empty_like(p), torch.empty_like(p)) for p in self.params]
        self.in_place = True
        """Whether a step in which every slice learns may run in place (bitwise the same
        numbers as the masked update; False forces the masked one, which tests compare with)."""

    def zero_grad(self) -> None:
        """Drop every gradient (``p.grad = None``), as torch's ``zero_grad()`` does by default."""
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self, mask: torch.Tensor) -> None:
        """One Adam step for the slices where ``mask`` ((S,) bool) is True."""
        self.steps += mask.to(torch.float64)
        t = self.steps.clamp(min=1.0)  # slices that never stepped are masked out anyway
        step_size = (self.lr / (1.0 - self.beta1**t)).to(torch.float32)
        correction2_sqrt = (1.0 - self.beta2**t).sqrt().to(torch.float32)
        every = self.in_place and bool(mask.all())
        for p, m, v, (a, b) in zip(
            self.params, self.exp_avg, self.exp_avg_sq, self._scratch, strict=True
        ):
            shape = (-1,) + (1,) * (p.dim() - 1)
            grad = p.grad
            if every:
                # Once every seed learns (almost all steps), the same operations, in place and
                # into two preallocated buffers: no masked copies, no new tensors (each would
                # be a fresh allocation of the layer's size), and bitwise the same numbers.
                m.lerp_(grad, 1.0 - self.beta1)
                torch.mul(grad, 1.0 - self.beta2, out=a).mul_(grad)  # (1 − β2) g²
                v.mul_(self.beta2).add_(a)
                torch.sqrt(v, out=a).div_(correction2_sqrt.view(shape)).add_(self.eps)
                torch.mul(m, step_size.view(shape), out=b).div_(a)
                p.sub_(b)
                continue
            keep = mask.view(shape)
            new_m = m.lerp(grad, 1.0 - self.beta1)
            new_v = v * self.beta2 + (1.0 - self.beta2) * grad * grad
            denom = new_v.sqrt() / correction2_sqrt.view(shape) + self.eps
            new_p = p - step_size.view(shape) * new_m / denom
            p.copy_(torch.where(keep, new_p, p))
            m.copy_(torch.where(keep, new_m, m))
            v.copy_(torch.where(keep, new_v, v))

    @torch.no_grad()
    def reset(self, index: int) -> None:
        """Slice ``index`` starts afresh (a new seed in the slot): no steps, zero moments."""
        self.steps[index] = 0.0
        for m, v in zip(self.exp_avg, self.exp_avg_sq, strict=True):
            m[index] = 0.0
            v[index] = 0.0

    def keep(self, index: torch.Tensor, params) -> None:
        """Keep only the slices ``index`` (finished seeds leave), on the new ``params``."""
        self.params = list(params)
        self.steps = self.steps[index].clone()
        self.exp_avg = [m[index].clone() for m in self.exp_avg]
        self.exp_avg_sq = [v[index].clone() for v in self.exp_avg_sq]
        self._scratch = [(torch.empty_like(p), torch.empty_like(p)) for p in self.params]


class FusedSliceAdam:
    """torch's fused Adam over stacked ``(S, …)`` parameters, with one step counter per slice.

    ``torch.optim.Adam(fused=True)`` keeps one step count per tensor, so a seed that joins a
    running group (``train_many``'s ``slots``) would inherit the others' bias correction. This
    optimiser calls the same fused kernel (``torch._fused_adam_``) on each seed's slice of
    each tensor, with that seed's own step count: the kernel works element by element and
    every slice holds a whole number of vectors (:data:`BIAS_PAD`), so a slice gets bitwise
    the numbers ``torch.optim.Adam(fused=True)`` gives it in a group that started together
    (``tests/test_batched.py``). Slices outside the mask are not passed at all: their weights
    and moments stay as they are.

    Unlike :class:`SliceAdam` (whose own arithmetic rounds a little differently), it is for
    groups whose seeds would all start learning at the same step if they started together —
    the uniform, quantile and prioritized memories — so a seed's numbers stay those of the
    shipped runs.
    """

    BETAS = (0.9, 0.999)
    EPS = 1e-8

    def __init__(self, params, lr: float):
        self.params = list(params)
        self.lr = float(lr)
        n = self.params[0].shape[0]
        # one float32 scalar per seed, as torch's Adam keeps one per tensor
        self.steps = [torch.zeros(()) for _ in range(n)]
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]

    def zero_grad(self) -> None:
        """Drop every gradient (``p.grad = None``), as torch's ``zero_grad()`` does by default."""
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self, mask: torch.Tensor) -> None:
        """One Adam step for the slices where ``mask`` ((S,) bool) is True."""
        on = [bool(x) for x in mask.tolist()]
        chosen = [i for i, x in enumerate(on) if x]
        if not chosen:
            return
        params, grads, exp_avgs, exp_avg_sqs, steps = [], [], [], [], []
        for p, m, v in zip(self.params, self.exp_avg, self.exp_avg_sq, strict=True):
            slices = zip(
                p.detach().unbind(0), p.grad.unbind(0), m.unbind(0), v.unbind(0), strict=True
            )
            for i, (p_i, g_i, m_i, v_i) in enumerate(slices):
                if on[i]:
                    params.append(p_i)
                    grads.append(g_i)
                    exp_avgs.append(m_i)
                    exp_avg_sqs.append(v_i)
                    steps.append(self.steps[i])
        torch._foreach_add_([self.steps[i] for i in chosen], 1)  # once per seed, as torch's
        beta1, beta2 = self.BETAS
        torch._fused_adam_(
            params,
            grads,
            exp_avgs,
            exp_avg_sqs,
            [],
            steps,
            amsgrad=False,
            lr=self.lr,
            beta1=beta1,
            beta2=beta2,
            weight_decay=0.0,
            eps=self.EPS,
            maximize=False,
        )

    @torch.no_grad()
    def reset(self, index: int) -> None:
        """Slice ``index`` starts afresh (a new seed in the slot): no steps, zero moments."""
        self.steps[index] = torch.zeros(())
        for m, v in zip(self.exp_avg, self.exp_avg_sq, strict=True):
            m[index] = 0.0
            v[index] = 0.0

    def keep(self, index: torch.Tensor, params) -> None:
        """Keep only the slices ``index`` (finished seeds leave), on the new ``params``."""
        self.params = list(params)
        self.steps = [self.steps[i] for i in index.tolist()]
        self.exp_avg = [m[index].clone() for m in self.exp_avg]
        self.exp_avg_sq = [v[index].clone() for v in self.exp_avg_sq]


ADAMS = ("torch", "slice", "fused_slice")
"""The optimisers of ``train_many``'s stacked networks: torch's fused Adam (one step count
for all seeds), :class:`SliceAdam` and :class:`FusedSliceAdam` (one per seed)."""


class _BatchedLearner:
    """The stacked online network, its Adam, an optional stacked target network.

    ``per_seed_start``: seeds may start learning at different steps (a cluster memory, or a
    seed that takes a finished one's slot): per-seed learning-step counts (for the
    target-network copies) and an Adam with one step count per seed, ``adam`` (one of
    :data:`ADAMS`; default :class:`SliceAdam` with ``per_seed_start``, else torch's).
    """

    def __init__(
        self,
        agents: Sequence[DQNAgent],
        config: DQNConfig,
        per_seed_start: bool = False,
        adam: str | None = None,
    ):
        self.online = BatchedQNetwork([a.online for a in agents])
        self.per_seed_start = bool(per_seed_start)
        adam = adam if adam is not None else ("slice" if self.per_seed_start else "torch")
        if adam not in ADAMS:
            raise ValueError(f"adam must be one of {', '.join(ADAMS)}, got {adam!r}")
        if (adam == "torch") == self.per_seed_start:
            raise ValueError(
                f"adam={adam!r} with per_seed_start={self.per_seed_start}: seeds that start "
                "learning at different steps need one step count each ('slice' or "
                "'fused_slice'), seeds that start together torch's ('torch')"
            )
        if adam == "slice":
            self.optimizer = SliceAdam(self.online.parameters(), lr=config.learning_rate)
        elif adam == "fused_slice":
            self.optimizer = FusedSliceAdam(self.online.parameters(), lr=config.learning_rate)
        else:
            self.optimizer = torch.optim.Adam(
                self.online.parameters(), lr=config.learning_rate, fused=True
            )
        self.seed_learning_steps = np.zeros(len(agents), dtype=np.int64)
        self.gamma = float(config.gamma)
        self.loss = config.loss
        self.max_grad_norm = config.max_grad_norm
        self.target_update = int(config.target_update)
        self.double_dqn = bool(config.double_dqn)
        self.target = None
        if self.target_update:
            self.target = BatchedQNetwork([a.online for a in agents]).requires_grad_(False)
        self.learning_steps = 0

    def replace(self, index: int, agent: DQNAgent) -> None:
        """A new seed takes slot ``index``: its initial weights (online and target), no
        learning steps, fresh Adam moments. The other slices are untouched."""
        if not self.per_seed_start:
            raise RuntimeError("a seed can take a slot only with per_seed_start")
        self.online.replace(index, agent.online)
        if self.target is not None:
            self.target.replace(index, agent.online)
        self.seed_learning_steps[index] = 0
        self.optimizer.reset(index)

    def keep(self, slices: Sequence[int]) -> None:
        """Keep only ``slices`` of the stacked weights, with their Adam moments and target.

        Seeds that finished early stop costing compute: the remaining ones continue exactly
        as before (Adam is elementwise, so slicing its state changes nothing for them).
        """
        index = torch.as_tensor(list(slices), dtype=torch.long)
        self.seed_learning_steps = self.seed_learning_steps[list(slices)]
        if not self.per_seed_start:
            old_state = {id(p): self.optimizer.state.get(p, {}) for p in self.online.parameters()}
        old_ids = [id(p) for p in self.online.parameters()]
        for network in (self.online, self.target):
            if network is None:
                continue
            for params in (network.weights, network.biases):
                for j in range(len(params)):
                    sliced = params[j].detach()[index].clone()
                    params[j] = nn.Parameter(sliced, requires_grad=network is self.online)
        if self.per_seed_start:
            self.optimizer.keep(index, self.online.parameters())
            return
        self.optimizer = torch.optim.Adam(
            self.online.parameters(), lr=self.optimizer.defaults["lr"], fused=True
        )
        for old_id, param in zip(old_ids, self.online.parameters(), strict=True):
            state = old_state[old_id]
            if state:
                self.optimizer.state[param] = {
                    "step": state["step"].clone(),
                    "exp_avg": state["exp_avg"][index].clone(),
                    "exp_avg_sq": state["exp_avg_sq"][index].clone(),
                }

    @torch.no_grad()
    def clip_gradients(self) -> None:
        """Clip each seed's gradient to L2 norm ``max_grad_norm``, as
        ``torch.nn.utils.clip_grad_norm_`` does for one network: the norm is over all of that
        seed's slices, and the scale ``min(1, max / (norm + 1e-6))`` applies to them only.

        Each seed's sum of squares is reduced on its own, exactly as in a group of one: one
        ``sum`` per seed and tensor, then one over that seed's tensors. Stacked reductions
        (``sum(dim=1)`` over the ``(S, n)`` squares, ``sum(dim=0)`` over the tensors) would be
        fewer calls, but torch picks their kernels by the number of rows, and with 4 to 7 seeds
        (among other counts) some seeds' sums come out in another order than alone. The scale
        of a clipped step, and from there a seed's whole run, would then depend on its group
        (found on LunarLander: ``results/slow_per_fresh/README.md``, ``tests/test_batched.py``).
        """
        grads = [p.grad for p in self.online.parameters()]
        by_tensor = [torch.stack([row.sum() for row in (g * g).flatten(1)]) for g in grads]
        by_seed = torch.stack(by_tensor, dim=1)  # (S, tensors), each seed's row contiguous
        squares = torch.stack([row.sum() for row in by_seed])
        scale = (self.max_grad_norm / (squares.sqrt() + 1e-6)).clamp(max=1.0)
        for g in grads:
            g.mul_(scale.view((-1,) + (1,) * (g.dim() - 1)))

    def greedy(self, states: np.ndarray) -> np.ndarray:
        """(S, d) states → (S,) greedy actions."""
        with torch.inference_mode():
            return self.online(torch.from_numpy(states)[:, None]).argmax(dim=2)[:, 0].numpy()

    def learn(self, batches: Sequence, learning: np.ndarray | None = None) -> np.ndarray:
        """One gradient step for every seed, on one :class:`Batch` per seed.

        Args:
            batches: one batch per slice.
            learning: (S,) bool, the seeds that learn at this step (None: all). The others'
                batches are placeholders; their slices are left untouched (``per_seed_start``
                learners only: otherwise all seeds learn together).

        Returns the (S,) per-seed losses; the (S, B) TD errors are kept in
        ``last_td_errors`` (for prioritized replay, whose ``weights`` weight the errors).
        """
        if learning is not None and not self.per_seed_start and not learning.all():
            raise RuntimeError("seeds start learning at different steps: use per_seed_start")
        states, actions, rewards, next_states, terminated = (
            np.stack(arrays) for arrays in list(zip(*batches, strict=True))[:5]
        )
        s, s2 = torch.from_numpy(states), torch.from_numpy(next_states)
        a = torch.from_numpy(actions).unsqueeze(2)
        r, terminated = torch.from_numpy(rewards), torch.from_numpy(terminated)
        # Unlike the single agent, Q(s') gets its own forward without autograd: with S
        # stacked networks the backward pass dominates, and a stacked (s, s') forward would
        # make it twice as long (benchmarks/bench_train_many.py).
        q = self.online(s)
        if self.target is None:
            with torch.no_grad():
                next_value = self.online(s2).max(dim=2).values
        else:
            next_value = target_network_values(s2, self.online, self.target, self.double_dqn)
        target = bootstrap_targets(r, next_value, terminated, self.gamma)
        td_errors = q.gather(2, a).squeeze(2) - target
        losses = td_loss(td_errors, self.loss)
        weights = [b.weights for b in batches]
        if any(w is not None for w in weights):  # prioritized: importance-sampling weights
            # a seed that is not learning yet has a placeholder batch without weights
            ones = np.ones(len(batches[0].actions), dtype=np.float32)
            stacked = np.stack([ones if w is None else w for w in weights])
            losses = torch.from_numpy(stacked) * losses
        per_seed = torch.mean(losses, dim=1)
        self.last_td_errors = td_errors.detach().numpy()
        if not self.per_seed_start:
            loss = per_seed.sum()  # each slice's gradient is its own seed's gradient
            apply_gradient_step(self, loss)
            self.seed_learning_steps += 1
            return per_seed.detach().numpy()
        if learning is None:
            learning = np.ones(len(batches), dtype=bool)
        mask = torch.from_numpy(np.asarray(learning, dtype=bool))
        loss = (per_seed * mask).sum()  # a seed that is not learning yet gets no gradient
        self.optimizer.zero_grad()
        loss.backward()
        if self.max_grad_norm is not None:
            self.clip_gradients()
        self.optimizer.step(mask)
        self.seed_learning_steps += mask.numpy()
        if self.target is not None:
            due = mask.numpy() & (self.seed_learning_steps % self.target_update == 0)
            if due.any():
                with torch.no_grad():
                    for mine, theirs in zip(
                        list(self.target.parameters()), list(self.online.parameters()), strict=True
                    ):
                        mine[torch.from_numpy(due)] = theirs[torch.from_numpy(due)]
        return per_seed.detach().numpy()


def train_many(
    config: DQNConfig,
    seeds: Sequence[int],
    progress: bool = True,
    threads: int | None = 1,
    slots: int | None = None,
) -> list[TrainResult]:
    """Train one agent per seed, in lockstep, with stacked networks.

    Each seed follows exactly the rules of :func:`~dqn_lessons.train.train` (same learning
    start, ε schedule, memory, budgets; ``config.seed`` is replaced by each seed). Results
    agree with single runs in distribution, not bit for bit: batched matrix products round
    differently, and a rare flipped argmax makes trajectories part.

    Args:
        config: the configuration shared by all seeds.
        seeds: distinct ints >= 0.
        progress: a ``tqdm.auto`` bar over environment steps.
        threads: torch threads during the run (None: leave torch's setting alone).
        slots: at most this many seeds train at once (default: all). When a seed finishes,
            the next seed of ``seeds`` takes its slot, so the group stays full instead of
            running its last seeds nearly alone: a step costs about the same for 1 seed as for
            6 (benchmarks/bench_grid.py). Each seed's numbers are the same either way.

    Returns:
        One :class:`~dqn_lessons.train.TrainResult` per seed, in the order of ``seeds``;
        ``seconds`` is the wall time from the moment that seed joined the group until it
        finished.

    >>> from dqn_lessons.config import PAPER_CONFIGS
    >>> tiny = replace(PAPER_CONFIGS["cl1"], episodes=3, learning_starts=64)
    >>> [len(r.scores) for r in train_many(tiny, seeds=[0, 1], progress=False)]
    [3, 3]
    >>> [r.scores.tolist() for r in train_many(tiny, [0, 1, 2], progress=False, slots=1)] == [
    ...     r.scores.tolist() for r in train_many(tiny, [0, 1, 2], progress=False)]
    True
    """
    if not isinstance(config, DQNConfig):
        raise ValueError(f"config must be a DQNConfig, got {type(config).__name__}")
    seeds = check_seeds(seeds)
    slots = len(seeds) if slots is None else check_int("slots", slots, 1)
    with torch_threads(threads):
        return _train_many(config, seeds, progress, min(slots, len(seeds)))


class _StackedGreedy:
    """The greedy actions of every active seed, from one forward of the stacked networks,
    computed the first time a seed asks (never, in a step where every seed explores)."""

    def __init__(self, learner: _BatchedLearner, states: np.ndarray):
        self.learner, self.states, self.actions = learner, states, None

    def __call__(self, i: int) -> int:
        if self.actions is None:
            self.actions = self.learner.greedy(self.states)
        return int(self.actions[i])


def _train_many(
    config: DQNConfig, seeds: list[int], progress: bool, slots: int
) -> list[TrainResult]:
    def join(seed: int) -> SeedRun:
        run = SeedRun(replace(config, seed=seed))
        run.joined = time.perf_counter()
        return run

    pending = list(seeds)
    active = [join(pending.pop(0)) for _ in range(slots)]  # active[i] owns slice i
    # Seeds learn from different steps when a cluster memory's length falls behind the step
    # count (see the module docstring) or when a seed joins a running group; the Adam for it
    # is the one whose numbers the seed would get in a group that started together.
    per_seed_start = config.memory == "cluster" or bool(pending)
    adam = "slice" if config.memory == "cluster" else ("fused_slice" if pending else "torch")
    learner = _BatchedLearner([run.agent for run in active], config, per_seed_start, adam)
    max_steps = config.max_steps if config.max_steps is not None else np.inf
    results: dict[int, TrainResult] = {}
    group_steps = 0
    bar = tqdm(desc=f"{config.name} × {len(seeds)} seeds", disable=not progress, unit="step")
    while active:
        # 1. act (each seed learns once ITS memory holds learning_starts transitions, as it
        # would alone), 2. step and 3. store, seed by seed; one forward for the greedy actions
        greedy = _StackedGreedy(learner, np.stack([run.state for run in active]))
        for i, run in enumerate(active):
            run.store(run.act(partial(greedy, i)))
        group_steps += 1
        # 4. sample and learn: batched gradient steps for every active seed
        learns = np.array([run.learns_now() for run in active])
        if learns.any():
            for _ in range(config.gradient_steps):
                batches = [
                    run.sample()
                    if learns[i]
                    else _placeholder_batch(config.batch_size, run.state_dim)
                    for i, run in enumerate(active)
                ]
                losses = learner.learn(batches, learns).tolist()
                for i, run in enumerate(active):
                    if learns[i]:
                        run.learned(batches[i], losses[i], learner.last_td_errors[i])
        # 5. episodes that ended; a seed is done with its scored episodes or its step budget
        # (an episode cut short by the budget is not counted); the next seed takes its slot
        done = [
            i
            for i, run in enumerate(active)
            if (run.advance() and run.finished) or run.steps >= max_steps
        ]
        leaving = []
        for i in done:
            run = active[i]
            learner.online.copy_into(i, run.agent.online)
            results[run.config.seed] = run.result(time.perf_counter() - run.joined)
            if pending:
                active[i] = join(pending.pop(0))
                learner.replace(i, active[i].agent)
            else:
                leaving.append(i)
        if leaving:
            keep = [i for i in range(len(active)) if i not in leaving]
            if keep:
                learner.keep(keep)
            active = [active[i] for i in keep]
        if group_steps % TRIM_EVERY == 0:
            release_free_memory()
        bar.update(1)
    bar.close()
    return [results[seed] for seed in seeds]


def _placeholder_batch(batch_size: int, state_dim: int) -> Batch:
    """Zeros in the shape of a batch, for a seed that does not learn yet (its slice is masked)."""
    zeros = np.zeros((batch_size, state_dim), dtype=np.float32)
    return Batch(
        states=zeros,
        actions=np.zeros(batch_size, dtype=np.int64),
        rewards=np.zeros(batch_size, dtype=np.float32),
        next_states=zeros,
        terminated=np.zeros(batch_size, dtype=np.float32),
        indices=np.zeros(batch_size, dtype=np.int64),
        weights=None,
    )
