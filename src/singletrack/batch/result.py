"""The result of a batch job: the gridded-result protocol plus the job's provenance.

:class:`BatchResult` is a :class:`~singletrack.protocol.GriddedResult` (``to_xarray``, ``save``
as one netCDF file, ``load``) that also says how the job ran: chunks planned, computed and read
back from checkpoints, where they ran, and the wall time. Those go into the file as the
attributes :data:`PROVENANCE` and come back with :meth:`BatchResult.provenance_from`.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

from ..protocol import ATTR_KIND, GriddedResult, save_dataset, to_jsonable

__all__ = ["BatchResult", "PROVENANCE"]

#: the provenance attributes of a batch job's file
PROVENANCE = ("execution", "chunks_total", "chunks_computed", "chunks_resumed", "wall_time", "timing")


@dataclass(frozen=True)
class BatchResult(GriddedResult):
    """Base of the results of batch jobs (charts, observer charts, basins).

    Attributes
    ----------
    chunks_total, chunks_computed, chunks_resumed : int
        Chunks planned, computed by this run and read back from checkpoints.
    computed_chunks : tuple of int
        Indices of the chunks computed by this run (not stored in the file).
    execution : str
        ``"serial"``, ``"local dask (K workers)"``, ``"dask ADDRESS"``, a ``" + "`` of them, or
        ``"checkpoints"`` when every chunk was read back.
    wall_time : float
        Seconds the job took.
    extra : dict
        ``timing`` of the job's steps (not stored in the file).
    """

    chunks_total: int = field(default=0, kw_only=True)
    chunks_computed: int = field(default=0, kw_only=True)
    chunks_resumed: int = field(default=0, kw_only=True)
    computed_chunks: tuple = field(default=(), kw_only=True)
    execution: str = field(default="", kw_only=True)
    wall_time: float = field(default=0.0, kw_only=True)
    extra: dict = field(default_factory=dict, kw_only=True)

    #: attribute names of the file written before the protocol (new name -> old name), written by
    #: ``save(path, legacy=True)``
    _legacy_attrs: ClassVar[dict] = {}

    def provenance_attrs(self) -> dict:
        """The :data:`PROVENANCE` attributes of this result's file (``timing``, from ``extra``, as JSON)."""
        out = {k: getattr(self, k) for k in PROVENANCE if k != "timing"}
        out["timing"] = json.dumps(to_jsonable(self.extra.get("timing", {})))
        return out

    @staticmethod
    def provenance_from(attrs: dict) -> dict:
        """The provenance fields read back from a file's attributes (those it has)."""
        conv = {"execution": str, "chunks_total": int, "chunks_computed": int, "chunks_resumed": int,
                "wall_time": float}
        out = {k: conv[k](attrs[k]) for k in PROVENANCE if k in attrs and k in conv}
        if "timing" in attrs:
            out["extra"] = {"timing": json.loads(attrs["timing"])}
        return out

    def save(self, path, *, legacy: bool = False) -> Path:
        """Write the result as one netCDF file at ``path`` (``.nc`` appended when it has no suffix).

        Parameters
        ----------
        path : path
        legacy : bool
            Deprecated (goes away in the next release): write the file as before the result
            protocol, at exactly ``path`` (no suffix appended), with the old attribute names
            and without the protocol's ``singletrack_result`` attribute.

        Returns
        -------
        Path
            The file written.
        """
        if not legacy:
            return super().save(path)
        warnings.warn(f"{type(self).__name__}.save(path, legacy=True) is deprecated and goes away in the next "
                      "release; save(path) writes the same data as one protocol file (.nc appended when the path "
                      "has no suffix)", DeprecationWarning, stacklevel=2)
        ds = self.to_xarray()
        ds.attrs.pop(ATTR_KIND, None)
        for new, old in self._legacy_attrs.items():
            if new in ds.attrs:
                ds.attrs[old] = ds.attrs.pop(new)
        return save_dataset(ds, path)
