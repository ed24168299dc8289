#!/usr/bin/env python3
"""Renders a kustomization the way `kubectl kustomize` does, for exactly the
kustomize features deploy/ uses, so that the manifests can be validated on a
plain Debian 12 machine (Debian ships no kustomize; its kubernetes-client is
kubectl 1.20 with kustomize v2.0.3, too old for `patches:`).

Supported, with kustomize v5 semantics:
  resources   files, or directories holding a kustomization.yaml
  namespace   set on every namespaced object
  labels      pairs added to metadata.labels (includeSelectors and
              includeTemplates must be false: selectors stay untouched)
  images      name -> newName / newTag / digest, in pod-template containers
  patches     `path:` strategic-merge patches, matched by kind and name
Anything else in a kustomization is an error, never silently ignored.
Transformer order follows kustomize: patches, namespace, labels, images.

Usage: kustomize_lite.py DIR > rendered.yaml
"""
import copy
import os
import sys

import yaml

SUPPORTED = {"apiVersion", "kind", "resources", "namespace", "labels",
             "images", "patches"}
CLUSTER_SCOPED = {"Namespace", "ClusterRole", "ClusterRoleBinding",
                  "CustomResourceDefinition", "PersistentVolume",
                  "StorageClass", "PriorityClass", "IngressClass",
                  "MutatingWebhookConfiguration",
                  "ValidatingWebhookConfiguration"}
# kustomize's "legacy" output order; other kinds follow, then by name.
KIND_ORDER = ["Namespace", "ResourceQuota", "StorageClass",
              "CustomResourceDefinition", "ServiceAccount", "Role",
              "ClusterRole", "RoleBinding", "ClusterRoleBinding", "ConfigMap",
              "Secret", "Endpoints", "Service", "LimitRange", "PriorityClass",
              "PersistentVolume", "PersistentVolumeClaim", "Deployment",
              "StatefulSet", "CronJob", "PodDisruptionBudget"]
# Strategic-merge keys of the list fields deploy/ patches (Kubernetes'
# patchMergeKey); other lists are replaced, as kustomize does for them.
MERGE_KEYS = {"containers": "name", "initContainers": "name",
              "ephemeralContainers": "name", "volumes": "name",
              "env": "name", "volumeMounts": "mountPath",
              "imagePullSecrets": "name"}


class RenderError(Exception):
    pass


def load_docs(path):
    with open(path, encoding="utf-8") as f:
        docs = [d for d in yaml.safe_load_all(f) if d is not None]
    for d in docs:
        if not isinstance(d, dict) or "kind" not in d:
            raise RenderError(f"{path}: not a Kubernetes object")
    return docs


def key_of(obj):
    meta = obj.get("metadata", {})
    return (obj.get("apiVersion"), obj["kind"], meta.get("namespace"),
            meta.get("name"))


def merge_list(base, patch, field, where):
    key = MERGE_KEYS.get(field)
    if field == "ports" and all(isinstance(p, dict) for p in base + patch):
        key = "containerPort" if any("containerPort" in p for p in base) \
            else "port"
    if key is None or not all(isinstance(x, dict) for x in base + patch):
        return copy.deepcopy(patch)
    out = copy.deepcopy(base)
    # Items the base lacks come first, in the patch's order, as kustomize's
    # strategic merge (kyaml) writes them.
    added = []
    for item in patch:
        if key not in item:
            raise RenderError(f"{where}.{field}: patch item lacks {key}")
        for i, existing in enumerate(out):
            if existing.get(key) == item[key]:
                out[i] = merge(existing, item, f"{where}.{field}")
                break
        else:
            added.append(copy.deepcopy(item))
    return added + out


def merge(base, patch, where):
    """Strategic merge of `patch` into `base` (returns a new object)."""
    if not isinstance(base, dict) or not isinstance(patch, dict):
        return copy.deepcopy(patch)
    out = copy.deepcopy(base)
    for k, v in patch.items():
        if isinstance(k, str) and k.startswith("$"):
            raise RenderError(f"{where}: directive {k} is not supported")
        if v is None:
            out.pop(k, None)
        elif isinstance(v, list) and isinstance(out.get(k), list):
            out[k] = merge_list(out[k], v, k, where)
        elif isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v, f"{where}.{k}")
        else:
            out[k] = copy.deepcopy(v)
    return out


def apply_patch(objs, patch, source):
    name = patch.get("metadata", {}).get("name")
    hits = [i for i, o in enumerate(objs)
            if o["kind"] == patch["kind"]
            and o.get("metadata", {}).get("name") == name]
    if len(hits) != 1:
        raise RenderError(f"{source}: patch for {patch['kind']}/{name} "
                          f"matches {len(hits)} objects, expected 1")
    objs[hits[0]] = merge(objs[hits[0]], patch, f"{patch['kind']}/{name}")


def pod_containers(obj):
    spec = obj.get("spec", {}).get("template", {}).get("spec", {})
    return spec.get("containers", []) + spec.get("initContainers", [])


def set_image(objs, rule, source):
    if "name" not in rule:
        raise RenderError(f"{source}: images entry without name")
    for obj in objs:
        for c in pod_containers(obj):
            image = c.get("image", "")
            name = image.split("@")[0]
            last = name.rsplit("/", 1)[-1]
            if ":" in last:
                name = name[: len(name) - len(last)] + last.split(":")[0]
            if name != rule["name"]:
                continue
            new = rule.get("newName", name)
            if "digest" in rule:
                new += "@" + rule["digest"]
            elif "newTag" in rule:
                new += ":" + str(rule["newTag"])
            else:
                new = image.replace(name, new, 1)
            c["image"] = new


def render(directory):
    path = os.path.join(directory, "kustomization.yaml")
    with open(path, encoding="utf-8") as f:
        k = yaml.safe_load(f) or {}
    unknown = set(k) - SUPPORTED
    if unknown:
        raise RenderError(f"{path}: unsupported fields {sorted(unknown)}")

    objs = []
    for res in k.get("resources", []):
        p = os.path.normpath(os.path.join(directory, res))
        objs.extend(render(p) if os.path.isdir(p) else load_docs(p))
    seen = set()
    for o in objs:
        if key_of(o) in seen:
            raise RenderError(f"{path}: duplicate object {key_of(o)}")
        seen.add(key_of(o))

    for entry in k.get("patches", []):
        if set(entry) != {"path"}:
            raise RenderError(f"{path}: only `path:` patches are supported")
        p = os.path.join(directory, entry["path"])
        for patch in load_docs(p):
            apply_patch(objs, patch, p)
    if "namespace" in k:
        for o in objs:
            if o["kind"] not in CLUSTER_SCOPED:
                o.setdefault("metadata", {})["namespace"] = k["namespace"]
    for entry in k.get("labels", []):
        if entry.get("includeSelectors") or entry.get("includeTemplates"):
            raise RenderError(f"{path}: labels with selectors or templates "
                              "are not supported")
        for o in objs:
            labels = o.setdefault("metadata", {}).setdefault("labels", {})
            labels.update({str(a): str(b)
                           for a, b in entry.get("pairs", {}).items()})
    for rule in k.get("images", []):
        set_image(objs, rule, path)
    return objs


def sort_key(obj):
    kind = obj["kind"]
    rank = KIND_ORDER.index(kind) if kind in KIND_ORDER else len(KIND_ORDER)
    return (rank, kind, obj.get("metadata", {}).get("name", ""))


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    try:
        objs = sorted(render(sys.argv[1]), key=sort_key)
    except (RenderError, OSError, yaml.YAMLError) as e:
        sys.exit(f"kustomize_lite: {e}")
    yaml.safe_dump_all(objs, sys.stdout, sort_keys=True,
                       default_flow_style=False)


if __name__ == "__main__":
    main()
