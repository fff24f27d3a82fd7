cmake_minimum_required(VERSION 3.16)
project(cdpr_reconfig_interfaces)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/CableConnection.msg"
  "msg/ReconfigurationStep.msg"
  "msg/ReconfigurationPlan.msg"
  "msg/WinchState.msg"
  "msg/WinchStates.msg"
  "msg/ExecutionStatus.msg"
  "srv/PlanReconfiguration.srv"
  "srv/InjectFault.srv"
  "srv/VerifyPlan.srv"
  "action/ExecuteReconfiguration.action"
  DEPENDENCIES action_msgs builtin_interfaces geometry_msgs std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
