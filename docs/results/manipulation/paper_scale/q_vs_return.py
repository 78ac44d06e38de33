"""Q(s_t, a_t) of the checkpointed critic against the discounted Monte Carlo return of the replay's episodes."""
import csv, sys
import numpy as np, torch
from grasp_affordance.runs.runner import load_trainer
run = sys.argv[1]
tr = load_trainer(run)
rep = tr.updates.replay
n = len(rep)
rows = list(csv.DictReader(open(f"{run}/metrics.csv")))[: tr.episode]
lengths = np.array([int(r["length"]) for r in rows])
assert lengths.sum() == n, (lengths.sum(), n)
gamma = tr.agent.cfg.gamma
obs, act, rew, term = rep._obs[:n], rep._actions[:n], rep._rewards[:n], rep._terminals[:n]
ends = np.cumsum(lengths); starts = ends - lengths
print("episodes", len(rows), "transitions", n)
print("obs |max| per dim >10:", {i: round(float(v), 1) for i, v in enumerate(np.abs(obs).max(0)) if v > 10})
with torch.no_grad():
    for lo in range(0, len(rows), 250):
        idx = np.arange(lo, min(lo + 250, len(rows)))
        s0 = starts[idx]
        q = tr.agent.critic(torch.from_numpy(obs[s0]), torch.from_numpy(act[s0]))[0, :, 0].numpy()
        G = []
        for e in idx:
            r = rew[starts[e]:ends[e]]
            G.append(float(np.sum(r * gamma ** np.arange(len(r)))))
        G = np.array(G)
        print(f"episodes {lo+1}-{idx[-1]+1}: Q(s0,a0) mean {q.mean():.3f} (max {q.max():.2f})  MC return mean {G.mean():.3f} (max {G.max():.2f})  success {np.mean([float(rows[e]['success']) for e in idx]):.2f}")
    # all transitions of the last 250 episodes: Q against MC returns-to-go
    e0 = max(0, len(rows) - 250)
    sl = slice(starts[e0], n)
    q = tr.agent.critic(torch.from_numpy(obs[sl]), torch.from_numpy(act[sl]))[0, :, 0].numpy()
    g = np.zeros(n - starts[e0])
    for e in range(e0, len(rows)):
        r = rew[starts[e]:ends[e]]; acc = 0.0; out = np.zeros(len(r))
        for t in range(len(r) - 1, -1, -1):
            acc = r[t] + gamma * acc * (1 - term[starts[e] + t]); out[t] = acc
        g[starts[e] - starts[e0]: ends[e] - starts[e0]] = out
    print(f"last 250 episodes, every step: Q mean {q.mean():.3f}, MC mean {g.mean():.3f}, Q-MC mean {np.mean(q-g):.3f}, |Q-MC| 95th pct {np.percentile(np.abs(q-g),95):.3f}, Q max {q.max():.2f}, Q min {q.min():.2f}")
    print("reward: max", float(rew.max()), "terminal fraction", float(term.mean()))
tr.close()
tr = load_trainer(run)
with torch.no_grad():
    sl = slice(starts[e0], n)
    q = tr.agent.critic(torch.from_numpy(obs[sl]), torch.from_numpy(act[sl]))[0, :, 0].numpy()
    top = np.argsort(q)[-2000:]
    o = obs[sl][top]; rest = obs[sl]
    names = {"joint_vel |max|": slice(14, 21), "tip force symlog |max|": slice(32, 38), "object q": slice(50, 51), "gripper qpos": slice(28, 30)}
    for k, s in names.items():
        print(f"{k}: top-Q states {np.abs(o[:, s]).max(1).mean():.3f}  all {np.abs(rest[:, s]).max(1).mean():.3f}")
    print("top-Q states: Q mean", q[top].mean(), "reward mean", rew[sl][top].mean(), "terminal", term[sl][top].mean())
tr.close()
