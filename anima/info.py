"""The label registry's former module name: label plugins that import
``anima.info`` keep loading. New code imports :mod:`anima.labels`."""

from anima.labels import REGISTRY, Frame, Label, PluginError, get, label, load_plugins

__all__ = ["REGISTRY", "Frame", "Label", "PluginError", "get", "label", "load_plugins"]
