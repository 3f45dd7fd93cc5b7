"""Studies: the names of the modules a study is made of, in one place (earlier releases kept
them all here). The spec: `studies.spec`; the draws and the spec's full check: `studies.draws`;
the Dask execution: `studies.execution`; the statistics: `studies.statistics`; the report:
`studies.study_report`; the command (`python -m cddr_mj.study`, `main`, `rerun_main`):
`cddr_mj.cli.study`."""

from __future__ import annotations

from cddr_mj.core.errors import ConfigError  # noqa: F401

from cddr_mj.studies.spec import (  # noqa: F401
    PROG,
    DISTS,
    DIST_PARAMS,
    METRIC_COLUMNS,
    BUILTIN,
    Spec,
    _number,
    read_spec,
    MAX_SAMPLES,
    row_id,
    row_of,
    parse_spec_light,
    spec_hash,
    batches,
    load_spec,
)
from cddr_mj.studies.draws import (  # noqa: F401
    parse_spec,
    draw,
    sample_values,
    _anchor_coords,
    _set,
    sample_config,
    applied_values,
)
from cddr_mj.studies.execution import (  # noqa: F401
    TRANSIENT_S,
    row_metrics,
    run_batch,
    write_part,
    part_complete,
    read_table,
    SCHEDULER_SCHEMES,
    check_scheduler_address,
    dask_client,
    execute,
)
from cddr_mj.studies.statistics import (  # noqa: F401
    BOOTSTRAP,
    LEVEL,
    bootstrap_ci,
    summary,
    rank_first,
    p95_finding,
    PERMUTATIONS,
    FORCE_PARAMETERS,
    spearman_permutation,
    uses,
    drivers,
    driver_parameters,
)
from cddr_mj.studies.study_report import (  # noqa: F401
    report,
    _ecdf_figure,
)
