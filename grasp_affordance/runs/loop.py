"""The episode loop every runner shares: episodes up to a total, checkpoints on a schedule, and a deferred
interrupt, so that Ctrl-C or SIGTERM finishes the episode under way, checkpoints and stops.

Every runner's episodes run through :func:`run_episodes`, called by the run engine
(``grasp_affordance.runs.engine.run_experiment``); what an episode does and what a checkpoint holds stay the
runner's.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

from tqdm.auto import tqdm

from grasp_affordance.errors import InputError
from grasp_affordance.runs.checkpoint import DeferredInterrupt

Episode = Callable[[int], Mapping[str, str] | None]
"""Runs episode ``n`` to the end, its metrics row on disk; may return the progress bar's postfix."""
Save = Callable[[int], object]
"""Writes the checkpoint after episode ``n``."""


def run_episodes(
    done: int,
    total: int,
    episode: Episode,
    save: Save,
    checkpoint_every: int,
    progress: bool = False,
    saved: int | None = None,
    after: Callable[[int], object] | None = None,
) -> int:
    """Run episodes ``done + 1 .. total``; returns the last episode finished (``total`` unless interrupted,
    in which case ``KeyboardInterrupt`` propagates).

    A checkpoint follows every ``checkpoint_every``-th episode and the last. On the first interrupt the
    episode under way finishes, a checkpoint of it is written (unless one exists already) and
    ``KeyboardInterrupt`` is raised; a second interrupt stops at once, and then the newest checkpoint is the
    last complete one. ``saved`` is the episode of the newest checkpoint on disk (default ``done``).
    ``after(n)`` runs once episode ``n`` and its checkpoint are done (hooks, logs); an interrupt raised there
    is taken between episodes.
    """
    if checkpoint_every < 1:
        raise InputError(f"checkpoint_every must be >= 1, got {checkpoint_every}")
    last_saved = done if saved is None else saved
    finished = done
    # An interrupt inside an episode leaves the state mid-episode: nothing may be saved from it.
    between_episodes = True
    bar = tqdm(total=total, initial=done, unit="ep", disable=not progress, dynamic_ncols=True)
    try:
        with DeferredInterrupt("finishing this episode, then a checkpoint") as interrupt:
            for n in range(done + 1, total + 1):
                if interrupt.requested:
                    raise KeyboardInterrupt
                between_episodes = False
                postfix = episode(n)
                finished, between_episodes = n, True
                if n % checkpoint_every == 0 or n == total:
                    save(n)
                    last_saved = n
                if after is not None:
                    after(n)
                if postfix:
                    bar.set_postfix(postfix, refresh=False)
                bar.update(1)
    except KeyboardInterrupt:
        if between_episodes and finished != last_saved:
            save(finished)
        raise
    finally:
        bar.close()
    return finished


__all__ = ["Episode", "Save", "run_episodes"]
