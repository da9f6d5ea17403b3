/* stride_dxl_robot: fills the servo bus configuration from the robot model (one servo per
 * joint, in joint order: ID, model number, direction, offset, the joint's limits and the
 * Position P Gain the controller's compliance compensation assumes). The
 * only place the bus driver meets stride_model; the driver itself knows no model. */
#ifndef STRIDE_DXL_ROBOT_H
#define STRIDE_DXL_ROBOT_H

#include "stride_dxl.h"
#include "stride_model.h"

/* Append every joint of m to cfg (after stride_dxl_config_defaults). Returns -1 on success,
 * else the index of the first joint that could not be added (ID out of range or used twice,
 * direction not +/-1, too many joints); cfg then holds the joints before it. */
int stride_dxl_config_from_model(stride_dxl_config *cfg, const stride_model *m);

#endif
