"""``python -m symsweep.report <experiment>``: rebuild a sweep's tables from MLflow on demand."""

from symsweep.stages.report import main

if __name__ == "__main__":
    raise SystemExit(main())
