"""A stand-in for the background worker, for the end-to-end tests until ``robobarista
worker`` runs ``scene.segment``: a separate process that claims the queued segmentation
job from the platform's database and runs its handler (``segment_scene_job``), printing
each progress report, then finishes the job.

    python -m tests.e2e.segmentation_worker DATABASE_URL BLOB_DIR [--timeout-s 120]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from sqlalchemy.orm import Session

from server.blobstore import BlobStore
from server.db import make_engine
from server.services import jobs, scenes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("database_url")
    parser.add_argument("blob_dir", type=Path)
    parser.add_argument("--timeout-s", type=float, default=120)
    args = parser.parse_args(argv)
    engine = make_engine(args.database_url)
    blobs = BlobStore(args.blob_dir)
    deadline = time.monotonic() + args.timeout_s
    try:
        while time.monotonic() < deadline:
            with Session(engine) as db:
                job = jobs.claim_next_job(
                    db=db, worker_name="e2e-segmenter", kinds={scenes.SEGMENT_JOB}
                )
                if job is None:
                    time.sleep(0.2)
                    continue
                print(f"claimed job {job.id} {job.payload}", flush=True)

                def report(stage: str, fraction: float) -> None:
                    print(f"progress {stage} {fraction:.3f}", flush=True)

                try:
                    result = scenes.segment_scene_job(
                        db=db, blobs=blobs, payload=job.payload, progress=report
                    )
                except Exception as error:  # the job fails with the reason, as a worker's
                    db.rollback()
                    jobs.finish_job(db=db, job_id=job.id, error=str(error))
                    print(f"failed {error}", flush=True)
                    return 1
                jobs.finish_job(db=db, job_id=job.id, result=result)
                print(f"succeeded {result}", flush=True)
                return 0
        print("no segmentation job came", flush=True)
        return 2
    finally:
        engine.dispose()


if __name__ == "__main__":
    sys.exit(main())
