# The f32 GEMM rate PyTorch reaches on this machine (2 threads, 2048^3), to set beside
# `afrl bench learner`'s gemm_peak_gflops. Usage: runs/rsl-venv/bin/python tools/torch-gemm-rate.py
import time, torch
torch.set_num_threads(2)
n = 2048
a, b = torch.rand(n, n), torch.rand(n, n)
a @ b
best = 0.0
for _ in range(3):
    t, r = time.perf_counter(), 0
    while time.perf_counter() - t < 2:
        a @ b
        r += 1
    best = max(best, 2 * n**3 * r / (time.perf_counter() - t) / 1e9)
print(f"torch {torch.__version__} f32 {n}x{n}x{n}, 2 threads: best {best:.0f} GFLOP/s over 3 timings of 2 s")
