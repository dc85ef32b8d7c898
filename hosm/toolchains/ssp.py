"""SSP 1.0: a system of FMUs as ``SystemStructure.ssd`` plus ``resources/*.fmu``.

:func:`write_ssp` writes one; :func:`write_scenario_ssp` a scenario's, :func:`build_extras`
the ``Car3.ssp`` files of ``hosm build``, and :func:`scenario_ssp` is ``hosm ssp``. Read by
Ecos (API and command line) and by ``fmpy.ssp.simulate_ssp``.

References
----------
Modelica Association, "System Structure and Parameterization (SSP) 1.0", 2019.
"""
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .. import scenario as sc
from .common import ExternalMasterError, check_fmus

__all__ = ["SSP_NS", "OMS_ANNOTATION_TYPE", "oms_annotation", "write_ssp", "ssd_text",
           "parameter_set_names", "ssp_name", "write_scenario_ssp", "write_system_ssp",
           "write_car3_ssp", "build_extras", "scenario_ssp"]

#: the SSP 1.0 namespaces, by the prefixes Ecos matches literally, and OMSimulator's (its
#: vendor annotation, :func:`oms_annotation`)
SSP_NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd",
}

#: the ``type`` of OMSimulator's ``ssc:Annotation`` (a vendor annotation, SSP 1.0 section
#: 2.3.2: a reverse domain name; other tools skip it)
OMS_ANNOTATION_TYPE = "org.openmodelica"

for _prefix, _uri in SSP_NS.items():  # Ecos matches the literal prefixes ssd:, ssc:, ssv:
    ET.register_namespace(_prefix, _uri)


def _tag(prefix, name):
    return f"{{{SSP_NS[prefix]}}}{name}"


def _ssv_literal(type_name, value):
    if type_name == "Real":
        return repr(float(value))
    if type_name == "Boolean":
        return "true" if value else "false"
    return str(value)


def _parameter_set(parent, name, values, desc_inst):
    """An ``ssv:ParameterSet`` of one component's start values, under ``parent`` (or as a
    root when ``parent`` is None)."""
    attrs = {"version": "1.0", "name": name}
    pset = (ET.Element(_tag("ssv", "ParameterSet"), attrs) if parent is None else
            ET.SubElement(parent, _tag("ssv", "ParameterSet"), attrs))
    params = ET.SubElement(pset, _tag("ssv", "Parameters"))
    for var, value in values.items():
        t = desc_inst[var].type
        param = ET.SubElement(params, _tag("ssv", "Parameter"), {"name": var})
        ET.SubElement(param, _tag("ssv", t), {"value": _ssv_literal(t, value)})
    return pset


def oms_annotation(system, step):
    """Append to an ``ssd:System`` the annotation by which OMSimulator's classic importer
    (``oms_importFile``) and its command-line tool know the system's master: its fixed-step
    Jacobi master ``oms-ma`` at the communication step ``step``.

    Without it both refuse the system ("[NewSystem] internal error / Unable to add System",
    the command-line tool then aborts); OMSimulator's 3.x importer, Ecos and fmpy do not need
    it. It is a vendor annotation (``ssc:Annotation type="org.openmodelica"``), which SSP 1.0
    lets any tool skip, and the last child of the system, where the SSP 1.0 schema puts
    ``ssd:Annotations``. Its shape is the one OMSimulator writes when it exports a system.

    Parameters
    ----------
    system : xml.etree.ElementTree.Element
        The ``ssd:System``, its elements and connections already written.
    step : float
        The communication step [s], > 0.
    """
    step = float(step)
    if not 0.0 < step < float("inf"):
        raise ExternalMasterError(f"step = {step!r}: expected a finite communication step > 0")
    annotations = ET.SubElement(system, _tag("ssd", "Annotations"))
    annotation = ET.SubElement(annotations, _tag("ssc", "Annotation"),
                               {"type": OMS_ANNOTATION_TYPE})
    info = ET.SubElement(ET.SubElement(annotation, _tag("oms", "Annotations")),
                         _tag("oms", "SimulationInformation"))
    ET.SubElement(info, _tag("oms", "FixedStepMaster"), {
        "description": "oms-ma", "stepSize": repr(step), "absoluteTolerance": "0.0001",
        "relativeTolerance": "0.0001"})
    return annotations


def _document(root):
    tree = ET.ElementTree(root)
    ET.indent(tree, "  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _resource_names(fmus):
    """instance -> ``resources/<file>.fmu``: one file per distinct FMU."""
    resources, used = {}, {}
    for inst, fmu in fmus.items():
        key = str(Path(fmu).resolve())
        if key not in used:
            base = Path(fmu).name
            if base in used.values():
                base = f"{inst}_{base}"
            used[key] = base
        resources[inst] = f"resources/{used[key]}"
    return resources


def _connectors(fmus, conns, record, desc):
    """instance -> {variable: "input" | "output"}, in a stable order."""
    connectors = {inst: {} for inst in fmus}
    for si, sv, di, dv in conns:
        connectors[si][sv] = "output"
        connectors[di][dv] = "input"
    for inst, var in record:
        if desc[inst][var].causality == "output":
            connectors[inst].setdefault(var, "output")
    return connectors


def _component(elements, inst, source, connectors, starts, desc_inst, parameters, pset_name,
               ssv_files):
    comp = ET.SubElement(elements, _tag("ssd", "Component"), {
        "name": inst, "type": "application/x-fmu-sharedlibrary", "source": source})
    if connectors:
        conns = ET.SubElement(comp, _tag("ssd", "Connectors"))
        for var, kind in connectors.items():
            c = ET.SubElement(conns, _tag("ssd", "Connector"), {"name": var, "kind": kind})
            ET.SubElement(c, _tag("ssc", desc_inst[var].type))
    if starts:
        bindings = ET.SubElement(comp, _tag("ssd", "ParameterBindings"))
        if parameters == "inline":
            binding = ET.SubElement(bindings, _tag("ssd", "ParameterBinding"))
            values = ET.SubElement(binding, _tag("ssd", "ParameterValues"))
            _parameter_set(values, pset_name, starts, desc_inst)
        else:
            ssv = f"resources/{inst}.ssv"
            ssv_files[ssv] = _document(_parameter_set(None, pset_name, starts, desc_inst))
            ET.SubElement(bindings, _tag("ssd", "ParameterBinding"), {"source": ssv})


def write_ssp(path, fmus, connections, start_values, *, record=(), parameters="ssv",
              parameter_set_name="initialValues", system_name=None, start=None, stop=None,
              step=None):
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
    step : float, optional
        The communication step; when given, the system carries OMSimulator's annotation of
        its fixed-step master (:func:`oms_annotation`), which OMSimulator's classic importer
        and command-line tool need.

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
    system = check_fmus(fmus, connections, start_values, record, require_record=False)
    desc, conns, starts, record = (system.variables, system.connections, system.start_values,
                                   system.record)
    name = system_name or path.stem
    resources = _resource_names(fmus)
    connectors = _connectors(fmus, conns, record, desc)

    root = ET.Element(_tag("ssd", "SystemStructureDescription"), {
        "name": name, "version": "1.0", "generationTool": "hosm.toolchains.ssp"})
    system = ET.SubElement(root, _tag("ssd", "System"), {"name": name})
    elements = ET.SubElement(system, _tag("ssd", "Elements"))
    ssv_files = {}
    for inst in fmus:
        _component(elements, inst, resources[inst], connectors[inst], starts.get(inst),
                   desc[inst], parameters, parameter_set_name, ssv_files)
    if conns:
        connections_el = ET.SubElement(system, _tag("ssd", "Connections"))
        for si, sv, di, dv in conns:
            ET.SubElement(connections_el, _tag("ssd", "Connection"), {
                "startElement": si, "startConnector": sv, "endElement": di,
                "endConnector": dv})
    if step is not None:
        oms_annotation(system, step)
    if start is not None or stop is not None:
        ET.SubElement(root, _tag("ssd", "DefaultExperiment"), {
            k: repr(float(v)) for k, v in (("startTime", start), ("stopTime", stop))
            if v is not None})

    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", _document(root))
        written = set()
        for inst, fmu in fmus.items():
            if resources[inst] not in written:
                zf.write(fmu, resources[inst])
                written.add(resources[inst])
        for source, data in ssv_files.items():
            zf.writestr(source, data)
    return path


def ssd_text(ssp_path):
    """The ``SystemStructure.ssd`` of an SSP file (or of a folder holding one), as text."""
    ssp_path = Path(ssp_path)
    if ssp_path.is_dir():
        return (ssp_path / "SystemStructure.ssd").read_text(encoding="utf-8")
    with zipfile.ZipFile(ssp_path) as zf:
        return zf.read("SystemStructure.ssd").decode("utf-8")


def parameter_set_names(ssp_path):
    """Names of the ParameterSets bound in an SSP (inline or in .ssv files)."""
    ssp_path = Path(ssp_path)
    root = ET.fromstring(ssd_text(ssp_path))
    names = set()
    for binding in root.iter(f"{{{SSP_NS['ssd']}}}ParameterBinding"):
        for pset in binding.iter(f"{{{SSP_NS['ssv']}}}ParameterSet"):
            names.add(pset.get("name"))
        source = binding.get("source")
        if source:
            if ssp_path.is_dir():
                text = (ssp_path / source).read_bytes()
            else:
                with zipfile.ZipFile(ssp_path) as zf:
                    text = zf.read(source)
            names.add(ET.fromstring(text).get("name"))
    return names


# --------------------------------------------------------------------------------------
# a scenario's SSP, the build's Car3.ssp and `hosm ssp`
# --------------------------------------------------------------------------------------

def ssp_name(scenario_name):
    """``car3`` -> ``Car3``: the SSP's system name and file stem."""
    return scenario_name[:1].upper() + scenario_name[1:]


def write_scenario_ssp(scenario, build_dir, path=None):
    """Write the scenario's system as an SSP 1.0 file.

    The SSP holds the scenario's FMUs (``resources/<Model>.fmu``), its connections, its
    parameters (ParameterBindings to ``resources/<instance>.ssv``, ParameterSet
    ``initialValues``), ``DefaultExperiment`` 0 .. stop and OMSimulator's annotation of a
    fixed-step master at the scenario's tau (:func:`oms_annotation`); every recorded output
    is a connector, so ``fmpy.ssp.simulate_ssp`` reports it.

    Parameters
    ----------
    scenario : hosm.scenario.Scenario
    build_dir : path-like
        Folder of the FMUs.
    path : path-like, optional
        The file, by default ``<build_dir>/<Name>.ssp``.

    Returns
    -------
    pathlib.Path
    """
    build_dir = Path(build_dir)
    path = Path(path) if path is not None else build_dir / f"{ssp_name(scenario.name)}.ssp"
    return write_ssp(path, scenario.fmus(build_dir), list(scenario.connections),
                     scenario.parameters, record=scenario.record,
                     system_name=ssp_name(scenario.name), start=0.0, stop=scenario.stop,
                     step=scenario.tau)


def write_system_ssp(system, path, stop, step=None):
    """Write a checked system (:class:`~hosm.toolchains.common.FmuSystem`) as an SSP 1.0
    file named after it, with ``DefaultExperiment`` 0 .. ``stop`` and, given the
    communication ``step``, OMSimulator's annotation of its master: what a master that reads
    SSP files runs when it is given none (:func:`write_ssp`)."""
    return write_ssp(path, system.fmus, list(system.connections), system.start_values,
                     record=system.record, system_name=system.name, start=0.0, stop=stop,
                     step=step)


def write_car3_ssp(build_dir, scenario_name="car3"):
    """Write ``<build_dir>/Car3.ssp`` from the car3 scenario (see :func:`write_scenario_ssp`).

    ``build_dir`` resolved as ``hosm build`` does (:func:`hosm.builder.resolve_dest`).
    """
    from ..builder import resolve_dest
    build_dir = resolve_dest(build_dir)
    s = sc.load(scenario_name)
    return write_scenario_ssp(s, build_dir, build_dir / f"{ssp_name(s.name)}.ssp")


def build_extras(build_dir, quiet=True, backends=("python", "native")):
    """What the build writes after the FMUs: ``Car3.ssp`` beside each backend's FMUs,
    ``<build_dir>/Car3.ssp`` (pythonfmu), ``<build_dir>/native/Car3.ssp`` (native) and
    ``<build_dir>/native/fmi3/Car3.ssp`` (native FMI 3.0, which Ecos runs), by the same
    writer. Returns the paths."""
    from ..backends import fmu_dir
    dirs = [fmu_dir(build_dir, b) for b in backends]
    if "native" in backends:
        dirs.append(fmu_dir(build_dir, "native", 3))
    paths = [write_car3_ssp(d) for d in dirs]
    if not quiet:
        for path in paths:
            print(f"Car3.ssp: written {path}")
    return paths


def scenario_ssp(scenario, out=None, tau=None, stop=None, sets=(), backend="python",
                 build_dir=None, quiet=True):
    """``hosm ssp``: write a scenario's SSP 1.0 file (the ``backend``'s FMUs, and a user's
    FMU as it is); return its path (default ``out/<Scenario>.ssp``)."""
    from ..backends import ensure
    s = sc.load(scenario)
    sets = list(sets or ())
    if stop is not None and s.window[1] > stop:  # the SSP has no window
        sets.append(f"window=0:{stop!r}")
    s = s.with_overrides(tau=tau, stop=stop, sets=sets)
    paths = ensure(build_dir, backend, quiet=quiet)
    fmus = Path(next(iter(paths.values()))).parent
    path = Path(out) if out else Path("out") / f"{ssp_name(s.name)}.ssp"
    return write_scenario_ssp(s, fmus, path)
