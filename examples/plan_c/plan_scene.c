/* Plans sample INDEX of a scene file with a model folder through the C interface and prints the plan.
 *   plan_scene MODEL_DIR SCENES_FILE [INDEX] [inference.KEY=value ...] */
#include <stdio.h>
#include <stdlib.h>

#include <tddm/tddm.h>

static int fail(const char* what) {
  fprintf(stderr, "plan_scene: %s: %s\n", what, tddm_last_error());
  return 1;
}

int main(int argc, char** argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: plan_scene MODEL_DIR SCENES_FILE [INDEX] [inference.KEY=value ...]\n");
    return 2;
  }
  const long long index = argc > 3 ? atoll(argv[3]) : 0;
  tddm_planner* planner = NULL;
  tddm_scenes* scenes = NULL;
  tddm_scene* scene = NULL;
  tddm_plan plan;
  if (tddm_planner_create(argv[1], (const char* const*)(argv + 4), argc > 4 ? (size_t)(argc - 4) : 0, &planner) != TDDM_OK)
    return fail(argv[1]);
  if (tddm_scenes_open(argv[2], &scenes) != TDDM_OK) return fail(argv[2]);
  if (tddm_scene_create(&scene) != TDDM_OK || tddm_scenes_read(scenes, index, scene) != TDDM_OK) return fail("read");
  if (tddm_plan_scene(planner, scene, &plan) != TDDM_OK) return fail("plan");
  printf("sample %lld of %lld: kept anchor %d", index, (long long)tddm_scenes_count(scenes), plan.kept_anchor[0]);
  if (plan.paths > 1) printf(", %d", plan.kept_anchor[1]);
  printf(" (p = %.3f)\n", plan.kept_probability);
  for (int t = 9; t < TDDM_PLAN_POINTS; t += 10)
    printf("%.1f s  %.6f %.6f %.6f\n", 0.1 * (t + 1), plan.poses[t][0], plan.poses[t][1], plan.poses[t][2]);
  tddm_scene_destroy(scene);
  tddm_scenes_close(scenes);
  tddm_planner_destroy(planner);
  return 0;
}
