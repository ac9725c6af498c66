tddm_add_test(test_optimizer SOURCES test_optimizer.cpp LIBS tddm_train)
tddm_add_test(test_train_config SOURCES test_train_config.cpp LIBS tddm_train)
tddm_add_test(test_trainer SOURCES test_trainer.cpp LIBS tddm_train tddm_infer tddm_world)
tddm_add_test(test_checkpoint SOURCES test_checkpoint.cpp LIBS tddm_train)
