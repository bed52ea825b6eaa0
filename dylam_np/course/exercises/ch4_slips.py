"""The known slips of Chapter 4's DyLam exercises, so that a checker can say which one an answer makes.

Each ``*_slips(**args)`` returns ``[(outputs, what)]``: the outputs of one wrong variant of the
exercise on the case's inputs, and what the message says about it (the slip's name first, then
where it is explained: the equation, the errata entry). ``checking.slip_hint`` picks the one
an answer matches. For the DyLam classes, ``SlipWatch`` runs a ``SlippedDyLam`` per slip of
``DYLAM_SLIPS`` beside the student's, fed the same episodes (the same arrays), and names the
slip whose weights the student's have had at every update.
"""
import numpy as np

from .checking import NORMALISED_BEFORE_WEIGHTING, matches

#: Each slip of a DyLam class -> what the checker says about it.
DYLAM_SLIPS = {
    "literal": "the literal Eq. 4.5: you smooth with the previous queue mean R_{t-1}; smooth "
               "the previous smoothed value, Rbar_t = R_t + tau (Rbar_{t-1} - R_t) "
               "(docs/errata.md entry 1)",
    "tau_swapped": "tau on the wrong term: Eq. 4.5 keeps tau of the previous smoothed value, "
                   "Rbar_t = R_t + tau (Rbar_{t-1} - R_t), and takes 1 - tau of the new mean",
    "from_zero": "the first smoothed return is the first full queue's mean itself, not a step "
                 "from 0 (docs/errata.md entry 1)",
    "minus_eps": "the printed -eps: the thesis prints Eq. 4.7's denominator as sum_j "
                 "(e^zeta_j - 1) - eps; the project uses + eps (docs/errata.md entry 3). The "
                 "error is about 2 eps / sum_j (e^zeta_j - 1) relative: small, but not rounding",
    "no_clip": "the missing clip: Eq. 4.6's zeta is clipped to [0, 1] (docs/errata.md entry "
               "2); these returns pass R_min or R_max, and without the clip zeta leaves [0, 1] "
               "and a weight turns negative or too large",
    "no_copy": "the missing copy: your queue holds the caller's array itself, and the caller "
               "reuses that array for the next episode, so your queue's episodes all became "
               "the last one; store a copy (np.array(returns, dtype=float))",
    "partial_queue": "the weights stay uniform, 1/N, until the queue holds queue_len episodes "
                     "(docs/errata.md entry 5); you computed them from a queue not yet full",
    "queue_one_long": "an off-by-one in the reward queue: yours holds queue_len + 1 episodes; "
                      "Eq. 4.5's R_t is the mean of the last E = queue_len episodes, so drop the "
                      "oldest once the queue holds more than queue_len (docs/errata.md entry 4)",
    "queue_pop_before_append": "an off-by-one in the reward queue: yours holds queue_len + 1 "
                               "episodes once full (the oldest is dropped before the new one "
                               "is added); Eq. 4.5's R_t is the mean of the last E = queue_len "
                               "episodes (docs/errata.md entry 4)",
    "softmax": "a softmax in place of Eq. 4.7: lambda_i = e^zeta_i / sum_j e^zeta_j never "
               "reaches 0; Eq. 4.7 normalises e^zeta_i - 1, which is 0 for a mastered "
               "component, and adds eps to the denominator",
}


class SlippedDyLam:
    """DyLam (Eqs. 4.5-4.7, uniform until the queue is full, then an optional floor) with
    the one slip ``slip`` of ``DYLAM_SLIPS``."""

    def __init__(self, slip, r_min, r_max, queue_len, tau, eps, floor=0.0):
        self.slip, self.floor = slip, floor
        self.r_min, self.r_max = np.array(r_min, dtype=float), np.array(r_max, dtype=float)
        self.queue_len, self.eps = queue_len, eps
        self.tau = 1.0 - tau if slip == "tau_swapped" else tau
        self.queue, self.r_bar, self.r_prev = [], None, None
        self.weights = np.full(len(self.r_min), 1.0 / len(self.r_min))

    def add_episode(self, returns):
        if self.slip == "queue_pop_before_append" and len(self.queue) > self.queue_len:
            self.queue.pop(0)
        self.queue.append(returns if self.slip == "no_copy" else np.array(returns, dtype=float))
        if len(self.queue) > self.queue_len + (self.slip in ("queue_one_long", "queue_pop_before_append")):
            self.queue.pop(0)

    def update(self):
        full = len(self.queue) == self.queue_len + (self.slip == "queue_one_long")
        if self.slip == "queue_pop_before_append":
            full = len(self.queue) >= self.queue_len
        if full or (self.slip == "partial_queue" and self.queue):
            r_t = np.mean(self.queue, axis=0)
            old = self.r_prev if self.slip == "literal" else self.r_bar
            if old is None and self.slip == "from_zero":
                old = np.zeros_like(r_t)
            self.r_bar = r_t if old is None else r_t + self.tau * (old - r_t)
            self.r_prev = r_t
            zeta = (self.r_max - self.r_bar) / (self.r_max - self.r_min)
            if self.slip != "no_clip":
                zeta = np.clip(zeta, 0.0, 1.0)
            g = np.expm1(zeta)
            lam = g / (g.sum() - self.eps if self.slip == "minus_eps" else g.sum() + self.eps)
            if self.slip == "softmax":
                lam = np.exp(zeta) / np.exp(zeta).sum()
            self.weights = (1.0 - len(lam) * self.floor) * lam + self.floor
        return self.weights.copy()


class SlipWatch:
    """A ``SlippedDyLam`` per known slip, fed what the student's DyLam is fed; ``hint`` after
    each update names the slip whose weights the student's have had at every update so far."""

    def __init__(self, args, floor=0.0):
        args = {key: np.array(v, dtype=float) if key.startswith("r_") else v
                for key, v in args.items() if key != "floor"}
        self.alive = {slip: SlippedDyLam(slip, floor=floor, **args) for slip in DYLAM_SLIPS}

    def add_episode(self, returns):
        """``returns`` is the very array the student's ``add_episode`` gets."""
        for dylam in self.alive.values():
            dylam.add_episode(returns)

    def hint(self, expected, got):
        """After an update: " (<the slip>)" if ``got`` differs from ``expected`` and is the
        weights of a slip the student's have followed so far, else ""; drops the slips whose
        weights differ from ``got``."""
        with np.errstate(all="ignore"):
            outputs = {slip: dylam.update() for slip, dylam in self.alive.items()}
            followed = {slip: w for slip, w in outputs.items() if matches(("w",), w, got)}
            right = matches(("w",), expected, got)
        self.alive = {slip: self.alive[slip] for slip in followed}
        if right or not followed:
            return ""
        return f" ({DYLAM_SLIPS[next(iter(followed))]})"


# ---- Eqs. 4.5-4.7 and 4.12 as functions -----------------------------------------------------

def smooth_slips(r_bar_prev, r_t, tau):
    return [(r_t + (1.0 - tau) * (r_bar_prev - r_t), DYLAM_SLIPS["tau_swapped"])]


def inverse_score_slips(r_bar, r_min, r_max):
    zeta = (r_max - r_bar) / (r_max - r_min)
    return [(zeta, "the missing clip: Eq. 4.6's zeta is clipped to [0, 1] (docs/errata.md "
                   "entry 2): 1 at or below R_min, 0 at or above R_max"),
            (np.maximum(zeta, 0.0), "zeta is clipped at 1 too: a return below R_min has "
                                    "zeta 1 (Eq. 4.6, docs/errata.md entry 2)"),
            (np.minimum(zeta, 1.0), "zeta is clipped at 0 too: a return above R_max has "
                                    "zeta 0 (Eq. 4.6, docs/errata.md entry 2)"),
            (np.clip(1.0 - zeta, 0.0, 1.0), "that is the score; the inverse score of Eq. 4.6 "
                                            "is 1 at R_min and 0 at R_max")]


def weights_slips(zeta, eps):
    g = np.expm1(zeta)
    return [(g / (g.sum() - eps), DYLAM_SLIPS["minus_eps"]),
            (g / g.sum(), "the eps of Eq. 4.7 is missing: without it the weights are 0 / 0 "
                          "once every component is mastered (docs/errata.md entry 3)"),
            (np.exp(zeta) / np.exp(zeta).sum(), DYLAM_SLIPS["softmax"]),
            (g / (g.sum() + 1e-4), "use the eps you are given, not 1e-4")]


def _normalised(x, ddof=0, tiny=1e-8):
    return (x - x.mean(axis=0)) / (x.std(axis=0, ddof=ddof) + tiny)


DDOF = ("ddof: NumPy's std divides by B (ddof = 0), as PPO's normalisation does; yours divides "
        "by B - 1 (ddof = 1, torch.std's and pandas' default)")


def advantage_slips(advantages, lam):
    rhat = advantages @ lam
    slips = [(_normalised(rhat, ddof=1), DDOF),
             (_normalised(rhat, tiny=0.0), "the 1e-8 of (std + 1e-8) is missing; the error "
                                           "looks like rounding, but the checker's tolerance "
                                           "is 1e-8 relative"),
             (rhat, "PPO normalises rhat over the batch: (rhat - mean) / (std + 1e-8)")]
    joint = (advantages - advantages.mean()) / (advantages.std() + 1e-8)
    return slips + [(joint @ lam, NORMALISED_BEFORE_WEIGHTING + "; yours normalises the [B, N] "
                                  "advantages jointly, another reading of the thesis")]


def component_slips(advantages, lam):
    return [(_normalised(_normalised(advantages, ddof=1) @ lam, ddof=1), DDOF),
            (_normalised(_normalised(advantages, ddof=1) @ lam), DDOF + ", in the columns"),
            (_normalised(_normalised(advantages) @ lam, ddof=1), DDOF + ", in rhat"),
            (_normalised(advantages) @ lam, "rhat is normalised over the batch after the "
                                            "weighting too, as in check_weighted_advantage"),
            (_normalised(_normalised(advantages.T).T @ lam),
             "standardise each column (component) over the batch, axis=0, not each row")]
