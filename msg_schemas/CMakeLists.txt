cmake_minimum_required(VERSION 3.8)
project(preference_advice_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

# Every interface file, listed explicitly.
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AdviceEvent.msg"
  "msg/ArenaState.msg"
  "msg/PreferenceVector.msg"
  "msg/RunMetrics.msg"
  "srv/BeginRun.srv"
  "srv/ChooseAction.srv"
  "srv/ConfigureRobot.srv"
  "srv/ConfigureWorld.srv"
  "srv/EndRun.srv"
  "srv/GetExchangeStats.srv"
  "srv/LearnStep.srv"
  "srv/RequestAdvice.srv"
  "srv/ResetWorld.srv"
  "srv/StepWorld.srv"
)

# The PyPI wheels export *__rosidl_generator_py targets whose include folders name the
# machine that built them; CMake's generate step fails on those paths. Point them at this
# machine's Python and NumPy headers (see the ros2-jazzy-from-pypi note).
foreach(dep builtin_interfaces service_msgs)
  if(TARGET ${dep}::${dep}__rosidl_generator_py)
    set_target_properties(${dep}::${dep}__rosidl_generator_py PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
