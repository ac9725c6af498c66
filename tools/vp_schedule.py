"""The VP linear noise schedule (beta 0.1 to 20; nn/diffusion.h) and DPM-Solver++'s logSNR-uniform grid
(infer/solver.cpp), in plain Python: shared by the ONNX runner (tools/plan_onnx.py) and the PyTorch
reference sampler (tests/reference/sampler_ref.py)."""
import math


class VP:
    def __init__(self, beta_min=0.1, beta_max=20.0):
        self.b0, self.b1 = beta_min, beta_max

    def log_alpha(self, t):
        return -t * t * (self.b1 - self.b0) / 4.0 - self.b0 * t / 2.0

    def alpha(self, t):
        return math.exp(self.log_alpha(t))

    def sigma(self, t):
        return math.sqrt(max(0.0, 1.0 - math.exp(2.0 * self.log_alpha(t))))

    def lam(self, t):
        return self.log_alpha(t) - math.log(self.sigma(t))

    def t_of_lambda(self, lam):
        lm = math.log1p(math.exp(-2.0 * lam))
        return 2.0 * lm / (self.b0 + math.sqrt(self.b0 ** 2 + 2.0 * (self.b1 - self.b0) * lm))


def logsnr_grid(vp, t_max, t_min, steps):
    """steps + 1 times, lambda uniform from lambda(t_max) to lambda(t_min), the ends exact."""
    l0, l1 = vp.lam(t_max), vp.lam(t_min)
    g = [vp.t_of_lambda(l0 + (l1 - l0) * i / steps) for i in range(steps + 1)]
    g[0], g[-1] = t_max, t_min
    return g
