"""The SSP 1.0 writer: a system of FMUs as ``SystemStructure.ssd`` plus ``resources/*.fmu``.

Read by Ecos (API and command line) and by ``fmpy.ssp.simulate_ssp``; ``hosm build`` writes
``build/Car3.ssp`` and ``build/native/Car3.ssp`` with it (:mod:`hosm.toolchains.compare`).
"""
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from .masters import _SSP_NS, ExternalMasterError, _check_system, _describe

__all__ = ["write_ssp"]



def _ssv_literal(type_name, value):
    if type_name == "Real":
        return repr(float(value))
    if type_name == "Boolean":
        return "true" if value else "false"
    return str(value)


def _parameters_xml(values, desc_inst, indent):
    """``ssv:Parameter`` lines for one component's start values."""
    pad = " " * indent
    lines = []
    for var, value in values.items():
        t = desc_inst[var].type
        lines.append(f"{pad}<ssv:Parameter name={quoteattr(var)}><ssv:{t} "
                     f"value={quoteattr(_ssv_literal(t, value))}/></ssv:Parameter>")
    return lines


def write_ssp(path, fmus, connections, start_values, *, record=(), parameters="ssv",
              parameter_set_name="initialValues", system_name=None, start=None, stop=None):
    """Write an SSP 1.0 file (a zip of ``SystemStructure.ssd`` and ``resources/*.fmu``).

    The file loads in ``fmpy.ssp.simulation.simulate_ssp`` (its ssd validates against the
    SSP 1.0 schema fmpy ships) and in Ecos (Python API and command-line tool; Ecos matches
    the literal prefixes ``ssd:``, ``ssc:`` and ``ssv:``, which are used throughout).

    Parameters
    ----------
    path : path-like
        The ``.ssp`` file to write (overwritten).
    fmus : dict of str to path-like
        Instance name -> ``.fmu`` path. Each FMU is stored once as ``resources/<name>.fmu``.
    connections : list of tuple of str
        ``(src_instance, src_var, dst_instance, dst_var)``.
    start_values : dict of str to dict of str to float, int or bool
        Instance -> variable -> value, written as ParameterBindings of each component with
        parameter names relative to the component.
    record : list of tuple of str, optional
        Extra ``(instance, var)`` outputs to declare as connectors, so that fmpy's
        ``simulate_ssp`` (which reports connectors only) reports them. Entries that are not
        outputs are skipped (an unconnected input connector would be forced to 0.0 by fmpy).
    parameters : {"ssv", "inline"}, optional
        Write start values to ``resources/<instance>.ssv`` files referenced by
        ``source`` (default) or inline as ``ssd:ParameterValues``. Ecos reads both.
    parameter_set_name : str, optional
        Name of every component's ParameterSet, by default ``"initialValues"``. Ecos merges
        sets of one name across components and applies one only when it is named
        (``run_ecos_cli_ssp(..., parameter_set=...)`` finds it by itself).
    system_name : str, optional
        Name of the system and of the SSD, by default the file's stem.
    start, stop : float, optional
        Written to ``ssd:DefaultExperiment`` when given.

    Returns
    -------
    pathlib.Path
        The path written.

    Notes
    -----
    fmpy 0.3.32's ``simulate_ssp`` reads but never applies ParameterBindings: pass the same
    values as its ``parameter_set`` argument (an object with ``.parameters``, each with
    ``.name = "inst.var"`` and ``.value``; ``fmpy.ssp.ssd.ParameterSet`` and ``Parameter``
    do). Give it Python values: it converts a Boolean with ``value != 0.0``, so the string
    ``"false"`` read from an .ssv would become True.
    """
    if parameters not in ("ssv", "inline"):
        raise ExternalMasterError(f"parameters = {parameters!r}: expected 'ssv' or 'inline'")
    path = Path(path)
    desc = _describe(fmus)
    conns, starts, record = _check_system(desc, connections, start_values, record,
                                          require_record=False)
    name = system_name or path.stem
    pset_name = quoteattr(parameter_set_name)

    # resources: one file per distinct FMU
    resources, used = {}, {}
    for inst, fmu in fmus.items():
        key = str(Path(fmu).resolve())
        if key not in used:
            base = Path(fmu).name
            if base in used.values():
                base = f"{inst}_{base}"
            used[key] = base
        resources[inst] = f"resources/{used[key]}"

    # connectors per component, in a stable order
    connectors = {inst: {} for inst in fmus}
    for si, sv, di, dv in conns:
        connectors[si][sv] = "output"
        connectors[di][dv] = "input"
    for inst, var in record:
        if desc[inst][var].causality == "output":
            connectors[inst].setdefault(var, "output")

    ssv_files = {}
    lines = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<ssd:SystemStructureDescription'
             f' xmlns:ssc="{_SSP_NS["ssc"]}" xmlns:ssd="{_SSP_NS["ssd"]}"'
             f' xmlns:ssv="{_SSP_NS["ssv"]}" name={quoteattr(name)} version="1.0"'
             ' generationTool="hosm.toolchains.masters">',
             f"  <ssd:System name={quoteattr(name)}>",
             "    <ssd:Elements>"]
    for inst in fmus:
        lines.append(f"      <ssd:Component name={quoteattr(inst)} "
                     f'type="application/x-fmu-sharedlibrary" source={quoteattr(resources[inst])}>')
        if connectors[inst]:
            lines.append("        <ssd:Connectors>")
            for var, kind in connectors[inst].items():
                lines.append(f"          <ssd:Connector name={quoteattr(var)} "
                             f"kind={quoteattr(kind)}><ssc:{desc[inst][var].type}/>"
                             f"</ssd:Connector>")
            lines.append("        </ssd:Connectors>")
        if starts.get(inst):
            lines.append("        <ssd:ParameterBindings>")
            if parameters == "inline":
                lines += ["          <ssd:ParameterBinding>",
                          "            <ssd:ParameterValues>",
                          f'              <ssv:ParameterSet version="1.0" name={pset_name}>',
                          "                <ssv:Parameters>"]
                lines += _parameters_xml(starts[inst], desc[inst], 18)
                lines += ["                </ssv:Parameters>",
                          "              </ssv:ParameterSet>",
                          "            </ssd:ParameterValues>",
                          "          </ssd:ParameterBinding>"]
            else:
                source = f"resources/{inst}.ssv"
                ssv_files[source] = "\n".join(
                    ['<?xml version="1.0" encoding="UTF-8"?>',
                     f'<ssv:ParameterSet xmlns:ssc="{_SSP_NS["ssc"]}" '
                     f'xmlns:ssv="{_SSP_NS["ssv"]}" version="1.0" name={pset_name}>',
                     "  <ssv:Parameters>"]
                    + _parameters_xml(starts[inst], desc[inst], 4)
                    + ["  </ssv:Parameters>", "</ssv:ParameterSet>", ""])
                lines.append(f"          <ssd:ParameterBinding source={quoteattr(source)}/>")
            lines.append("        </ssd:ParameterBindings>")
        lines.append("      </ssd:Component>")
    lines.append("    </ssd:Elements>")
    if conns:
        lines.append("    <ssd:Connections>")
        for si, sv, di, dv in conns:
            lines.append(f"      <ssd:Connection startElement={quoteattr(si)} "
                         f"startConnector={quoteattr(sv)} endElement={quoteattr(di)} "
                         f"endConnector={quoteattr(dv)}/>")
        lines.append("    </ssd:Connections>")
    lines.append("  </ssd:System>")
    if start is not None or stop is not None:
        attrs = "".join(f' {k}="{float(v)!r}"' for k, v in (("startTime", start),
                                                            ("stopTime", stop)) if v is not None)
        lines.append(f"  <ssd:DefaultExperiment{attrs}/>")
    lines += ["</ssd:SystemStructureDescription>", ""]

    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", "\n".join(lines))
        written = set()
        for inst, fmu in fmus.items():
            if resources[inst] not in written:
                zf.write(fmu, resources[inst])
                written.add(resources[inst])
        for source, text in ssv_files.items():
            zf.writestr(source, text)
    return path
