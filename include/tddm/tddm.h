/* tddm's C interface: load a model folder (`tddm export`) and plan from scene tensors, from any
 * language with a C FFI. Opaque handles, status codes and one-line error messages; no C++ types cross
 * the boundary. Link with tddm::tddm (CMake: find_package(tddm)) or -ltddm.
 *
 *   tddm_planner* p;  tddm_scene* s;  tddm_plan plan;
 *   if (tddm_planner_create("models/tddm-world", NULL, 0, &p) != TDDM_OK) fprintf(stderr, "%s\n", tddm_last_error());
 *   tddm_scene_create(&s);
 *   tddm_scene_set(s, "lanes", lanes, 70 * 20 * 12);    ... every key the feature builder fills
 *   tddm_plan_scene(p, s, &plan);                       plan.poses[79] = the pose at 8 s
 *
 * Scenes hold the raw tensors of docs/scene-tensors.md (metres, radians, the ego frame at the
 * current time); the planner normalizes them as `tddm plan` does. Handles are not thread-safe: use
 * one planner per thread. */
#ifndef TDDM_TDDM_H
#define TDDM_TDDM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define TDDM_API_VERSION 1
#define TDDM_PLAN_POINTS 80

typedef enum tddm_status {
  TDDM_OK = 0,
  TDDM_ERROR = 1,            /* bad input: a missing or corrupt file, a wrong key or size (tddm_last_error) */
  TDDM_INVALID_ARGUMENT = 2, /* a NULL handle or pointer */
  TDDM_INTERNAL_ERROR = 3    /* anything else (out of memory, ...) */
} tddm_status;

typedef struct tddm_planner tddm_planner;
typedef struct tddm_scene tddm_scene;
typedef struct tddm_scenes tddm_scenes;

/* A plan: 80 poses of the rear axle, ego frame, at t = 0.1, 0.2, ... 8.0 s. */
typedef struct tddm_plan {
  double poses[TDDM_PLAN_POINTS][3]; /* x (m, forward), y (m, left), heading (rad) */
  int paths;                        /* 2 with asymmetric CFG, else 1 */
  int kept_anchor[2];               /* per path, the anchor kept by top-score pruning */
  double kept_probability;          /* softmax of the first call's scores at the kept anchor (last path) */
} tddm_plan;

int tddm_api_version(void);
/* The message of the last call on this thread that did not return TDDM_OK ("" if none). */
const char* tddm_last_error(void);
/* Threads of every parallel loop in the process (1 or more; the default is the core count). */
tddm_status tddm_set_threads(int threads);

/* ---- scenes ---- */
tddm_status tddm_scene_create(tddm_scene** out); /* every key zero */
void tddm_scene_destroy(tddm_scene* scene);
/* Values per sample of a scene key ("lanes": 70 * 20 * 12), or 0 for an unknown key. */
size_t tddm_scene_key_elements(const char* key);
/* Copies `count` values into `key` (count must equal its elements; bool keys: nonzero is true). */
tddm_status tddm_scene_set(tddm_scene* scene, const char* key, const float* values, size_t count);
tddm_status tddm_scene_get(const tddm_scene* scene, const char* key, float* values, size_t count);

/* Scene files (`tddm generate`, `tddm scenes`, the converters). */
tddm_status tddm_scenes_open(const char* path, tddm_scenes** out);
void tddm_scenes_close(tddm_scenes* scenes);
int64_t tddm_scenes_count(const tddm_scenes* scenes);
tddm_status tddm_scenes_read(tddm_scenes* scenes, int64_t index, tddm_scene* into);

/* ---- the planner ---- */
/* model_dir: a model folder; overrides: n strings "inference.KEY=value" (NULL when n is 0). */
tddm_status tddm_planner_create(const char* model_dir, const char* const* overrides, size_t n_overrides, tddm_planner** out);
void tddm_planner_destroy(tddm_planner* planner);
tddm_status tddm_plan_scene(tddm_planner* planner, const tddm_scene* scene, tddm_plan* out);

#ifdef __cplusplus
}
#endif

#endif /* TDDM_TDDM_H */
