"""A talus study split into shards that run as tasks on a Dask cluster, then merged into the
files one unsharded run writes (byte for byte).

On a Slurm cluster, with dask-jobqueue (`pip install dask-jobqueue`):

    python examples/dask_shards.py experiments/sobol.toml results/sobol --shards 16 --jobs 4

asks Slurm for 4 jobs of one worker each (edit `slurm_cluster` for your queue, cores and memory)
and runs the 16 shards on them. `--local` runs the same tasks on a LocalCluster of this machine's
processes instead (as tests/python/test_jobs.py does). A shard whose task fails is rerun by
Dask; a rerun of this script resumes each shard's folder instead of recomputing it.
"""

import argparse
from pathlib import Path

import talus


def slurm_cluster(jobs: int):
    from dask_jobqueue import SLURMCluster

    cluster = SLURMCluster(cores=4, processes=1, memory="4GB", walltime="02:00:00", job_name="talus-shard")
    cluster.scale(jobs=jobs)
    return cluster


def local_cluster(workers: int):
    from distributed import LocalCluster

    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)


def shard(study: str, out: str, k: int, n: int, samples: int | None) -> str:
    """One task: shard k of n into its own folder, resumed if a previous attempt left one."""
    folder = Path(out)
    resume = (folder / "manifest.json").exists()
    talus.study(study, out=folder, shard=(k, n), samples=samples, resume=resume, progress=False)
    return str(folder)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("study")
    parser.add_argument("out")
    parser.add_argument("--shards", type=int, default=8)
    parser.add_argument("--jobs", type=int, default=2, help="Slurm jobs (or local workers)")
    parser.add_argument("--samples", type=int, default=None, help="override the study's samples")
    parser.add_argument("--local", action="store_true", help="a LocalCluster instead of Slurm")
    args = parser.parse_args()

    from distributed import Client

    cluster = local_cluster(args.jobs) if args.local else slurm_cluster(args.jobs)
    with cluster, Client(cluster) as client:
        folders = [f"{args.out}.shards/{k}" for k in range(1, args.shards + 1)]
        tasks = [client.submit(shard, args.study, f, k, args.shards, args.samples, pure=False)
                 for k, f in enumerate(folders, start=1)]
        done = client.gather(tasks)
    result = talus.merge_shards(done, args.out)
    print(f"merged {len(done)} shards into {args.out}: {len(result.samples)} samples")
    print(result.indices.head())


if __name__ == "__main__":
    main()
