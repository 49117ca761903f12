import torch

from tracking_rl.tasks.metrics import convergence_time, first_done_mask, median


def _brute(err, alive, dt, thr, hold, horizon):
    h = round(hold / dt)
    out = []
    for e, a in zip(err.tolist(), alive.tolist()):
        t = horizon * dt
        for k in range(len(e)):
            window = range(k, k + h + 1)
            if k + h < len(e) and all(a[j] and e[j] < thr for j in window):
                t = k * dt
                break
        out.append(t)
    return torch.tensor(out)


def test_convergence_time_matches_a_brute_force_scan():
    g = torch.Generator().manual_seed(0)
    for _ in range(20):
        err = torch.rand(16, 60, generator=g) * 0.1
        done_at = torch.randint(5, 60, (16,), generator=g)
        alive = torch.arange(60)[None] <= done_at[:, None]
        got = convergence_time(err, alive, 0.1, threshold=0.05, hold_s=0.5, horizon_steps=60)
        assert torch.allclose(got, _brute(err, alive, 0.1, 0.05, 0.5, 60).float(), atol=1e-6)


def test_convergence_definition_edge_cases():
    dt = 0.1
    err = torch.ones(3, 50)
    err[0, 10:] = 0.01          # converges at step 10 and stays
    err[1, 10:20] = 0.01        # dips for only 1 s - 0.1 s: never converges
    err[2, 30:41] = 0.01        # 11 steps below = exactly 1 s held
    t = convergence_time(err, torch.ones(3, 50, dtype=torch.bool), dt, 0.05, 1.0, horizon_steps=150)
    assert torch.allclose(t, torch.tensor([1.0, 15.0, 3.0]))


def test_first_done_mask_and_median():
    done = torch.tensor([[False, True, False, True], [False, False, False, False]])
    assert first_done_mask(done).tolist() == [[True, True, False, False], [True, True, True, True]]
    assert median(torch.tensor([1.0, 3.0, 2.0, 10.0])) == 2.5
