# ctest -P script: install the build tree into a fresh prefix, configure and build a consumer
# project against it with find_package(Spindrift), run it on a scene, and run the installed CLI.
#   -DBUILD=<build dir> -DSOURCE=<source dir> -DWORK=<scratch dir> [-DPYTHON=<python3>]
file(REMOVE_RECURSE ${WORK})
file(MAKE_DIRECTORY ${WORK})
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  message("${out}")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}")
  endif()
endfunction()
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
foreach(f bin/spindrift include/spindrift/Simulation.h share/spindrift/scenes/dam_break_spray.json
          share/spindrift/blender/spindrift_blender.py lib/cmake/Spindrift/SpindriftConfig.cmake)
  if(NOT EXISTS ${WORK}/prefix/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()
run(${CMAKE_COMMAND} -S ${SOURCE}/tests/install/consumer -B ${WORK}/consumer
    -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_BUILD_TYPE=Release)
run(${CMAKE_COMMAND} --build ${WORK}/consumer)
file(WRITE ${WORK}/tank.json [=[
{ "name": "tank", "domain": { "min": [0,0,0], "max": [0.48,0.32,0.24], "voxel_size": 0.04 },
  "time": { "fps": 24, "frames": 3 },
  "liquid": { "initial": [ { "type": "box", "min": [0,0,0], "max": [0.2,0.2,0.24] } ] } }
]=])
run(${WORK}/consumer/step_scene ${WORK}/tank.json 3)
# The installed CLI runs on its own, its library found beside it.
run(${WORK}/prefix/bin/spindrift check ${WORK}/tank.json)
# The installed Python module imports from the prefix (its library found beside it).
if(PYTHON)
  file(GLOB module ${WORK}/prefix/lib*/python3/dist-packages/spindrift*.so)
  if(NOT module)
    message(FATAL_ERROR "not installed: the spindrift Python module")
  endif()
  get_filename_component(moduleDir ${module} DIRECTORY)
  # (A file, not -c: run()'s arguments are a list, and a ';' would split the program.)
  file(WRITE ${WORK}/check.py "import spindrift\n"
       "scene = spindrift.load_scene('${WORK}/tank.json')\n"
       "assert scene.name == 'tank' and scene.frames == 3, scene\n"
       "print('python module', spindrift.__version__, scene)\n")
  run(${CMAKE_COMMAND} -E env PYTHONPATH=${moduleDir} ${PYTHON} ${WORK}/check.py)
endif()
